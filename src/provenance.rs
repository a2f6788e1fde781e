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

/// Today's date in UTC as YYYY-MM-DD (the civil date of the Unix day; Hinnant's algorithm).
pub fn utc_date() -> String {
    let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    let z = (secs / 86_400) as i64 + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + if m <= 2 { 1 } else { 0 };
    format!("{y:04}-{m:02}-{d:02}")
}
