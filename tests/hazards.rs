//! What a GPU would expose that lavapipe hides, pinned where no adapter run can show it. (The
//! numerics a GPU's arithmetic may break -- sqrt, sin/cos, NaN tests -- are measured on the
//! adapter itself by the selftest's checks: tests/selftest.rs.)

/// The body of WGSL function `name` in `src` (from its signature to its closing brace).
fn function_body<'a>(src: &'a str, name: &str) -> &'a str {
    let start = src.find(&format!("fn {name}(")).unwrap_or_else(|| panic!("no fn {name}"));
    let open = start + src[start..].find('{').expect("a body");
    let mut depth = 0;
    for (k, c) in src[open..].char_indices() {
        match c {
            '{' => depth += 1,
            '}' => {
                depth -= 1;
                if depth == 0 {
                    return &src[open..open + k + 1];
                }
            }
            _ => {}
        }
    }
    panic!("fn {name}: unbalanced braces")
}

/// Code without its comments.
fn code(src: &str) -> String {
    src.lines().map(|l| l.split("//").next().unwrap()).collect::<Vec<_>>().join("\n")
}

#[test]
fn the_list_build_never_reads_back_a_texel_it_wrote() {
    // Vulkan and DX12 order an invocation's read of a storage texel after its own write to it;
    // Metal needs a texture fence there, which naga does not emit. So the list build reads the
    // old list and histories first and stores each new slot once (shaders/neighbor.wgsl). Here:
    // in build_list, every read of the read-write list and history texels (list_at, hist_at, or
    // a textureLoad of s_nbr / s_hist) comes before the first write (set_list, set_hist, or a
    // textureStore of them), in program order, and no loop both reads and writes them.
    let common = code(include_str!("../shaders/common.wgsl"));
    let neighbor = code(include_str!("../shaders/neighbor.wgsl"));
    // the accessors are what they say: list_at / hist_at load, set_list / set_hist store
    for (f, op) in [
        ("list_at", "textureLoad(s_nbr"),
        ("hist_at", "textureLoad(s_hist"),
        ("set_list", "textureStore(s_nbr"),
        ("set_hist", "textureStore(s_hist"),
    ] {
        assert!(function_body(&common, f).contains(op), "{f} no longer does {op}: update this test");
    }
    let body = function_body(&neighbor, "build_list");
    let reads = ["list_at(", "hist_at(", "textureLoad(s_nbr", "textureLoad(s_hist"];
    let writes = ["set_list(", "set_hist(", "textureStore(s_nbr", "textureStore(s_hist"];
    let first_write = writes.iter().filter_map(|w| body.find(w)).min().expect("build_list writes the list");
    let last_read = reads.iter().filter_map(|r| body.rfind(r)).max().expect("build_list reads the old list");
    assert!(
        last_read < first_write,
        "build_list reads a list or history texel (at byte {last_read}) after writing one (at byte {first_write}): \
         a read-after-write of its own texel, which Metal does not order without a fence"
    );
    // the carry loop only reads; the store loop only writes
    for chunk in body.split("for (").skip(1) {
        let lp = &chunk[..chunk.find("\n    }").unwrap_or(chunk.len())];
        let r = reads.iter().any(|x| lp.contains(x));
        let w = writes.iter().any(|x| lp.contains(x));
        assert!(!(r && w), "a loop of build_list both reads and writes list texels:\n{lp}");
    }
}
