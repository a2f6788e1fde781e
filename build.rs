// Records the git commit vibrodem is built from (provenance in summary.json and sweep points).
//
// A build must never invalidate itself: `git status` refreshes the index and, when it may, writes
// the refreshed index back, which would make the next cargo command see .git/index changed and
// compile the crate again. `--no-optional-locks` (GIT_OPTIONAL_LOCKS=0) keeps it read-only.
// The files watched are found through git itself, since in a worktree (or a submodule) .git is a
// file naming the real git directory, and a path that does not exist would rerun this script on
// every build.
use std::path::{Path, PathBuf};
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    Command::new("git")
        .arg("--no-optional-locks")
        .args(args)
        .env("GIT_OPTIONAL_LOCKS", "0")
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
}

fn main() {
    let commit = git(&["rev-parse", "HEAD"]).unwrap_or_else(|| "unknown".into());
    let dirty = git(&["status", "--porcelain", "--untracked-files=no"]).map(|s| !s.is_empty()).unwrap_or(false);
    println!("cargo:rustc-env=VIBRODEM_GIT_COMMIT={commit}{}", if dirty { "-modified" } else { "" });

    // What changes the commit or the dirty flag: HEAD, the branch it points to (a loose ref or
    // packed-refs, in the common git directory of a worktree), and the index.
    let here = std::env::current_dir().unwrap_or_else(|_| PathBuf::from("."));
    let abs = |p: String| {
        let p = PathBuf::from(p);
        if p.is_absolute() {
            p
        } else {
            here.join(p)
        }
    };
    let mut watch: Vec<PathBuf> = Vec::new();
    if let (Some(dir), Some(common)) = (git(&["rev-parse", "--git-dir"]), git(&["rev-parse", "--git-common-dir"])) {
        let (dir, common) = (abs(dir), abs(common));
        watch.push(dir.join("HEAD"));
        watch.push(dir.join("index"));
        if let Some(head_ref) = git(&["symbolic-ref", "-q", "HEAD"]) {
            watch.push(common.join(&head_ref));
        }
        watch.push(common.join("packed-refs"));
    }
    // a missing path would make cargo rerun this script on every build: watch only what exists
    for p in watch.iter().filter(|p| Path::new(p).exists()) {
        println!("cargo:rerun-if-changed={}", p.display());
    }
    // without git (a source tarball): nothing to watch but this script
    println!("cargo:rerun-if-changed=build.rs");
}
