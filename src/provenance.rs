//! What produced a result: the vibrodem version, the git commit it was built from, the adapter,
//! and the resolved scenario (after --set) with its hash. summary.json and every sweep point
//! carry it; the resolved scenario is also written next to the results.

use serde_json::json;

use crate::scenario::{self, Scene};

pub const VERSION: &str = env!("CARGO_PKG_VERSION");
pub const GIT_COMMIT: &str = match option_env!("VIBRODEM_GIT_COMMIT") {
    Some(c) => c,
    None => "unknown",
};

/// The hash of a scene's resolved scenario, as 16 hex digits.
pub fn scenario_hash(scene: &Scene) -> String {
    format!("{:016x}", scenario::text_hash(&scene.resolved))
}

pub fn record(adapter: &str, scene: &Scene) -> serde_json::Value {
    json!({
        "vibrodem_version": VERSION,
        "git_commit": GIT_COMMIT,
        "adapter": adapter,
        "scenario": scene.source,
        "scenario_hash": scenario_hash(scene),
    })
}
