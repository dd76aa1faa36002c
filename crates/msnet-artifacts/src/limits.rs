//! Limits on what a file or a flag can make a stage allocate or compute, checked before the work starts. Each
//! refusal names the value, what it implies and the limit.

/// Memory a stage may plan to use when the machine's available memory cannot be read (not Linux).
pub const FALLBACK_MEMORY_BYTES: u64 = 8 << 30;

/// The memory a stage may plan to use: 3/4 of the available memory (`MemAvailable` of `/proc/meminfo`), or
/// [`FALLBACK_MEMORY_BYTES`] where that cannot be read.
pub fn memory_budget() -> u64 {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|text| {
            text.lines()
                .find(|l| l.starts_with("MemAvailable:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok())
        })
        .map_or(FALLBACK_MEMORY_BYTES, |kib| {
            kib.saturating_mul(1024) / 4 * 3
        })
}

/// A planned allocation above the memory budget: what asked for it, its size and the budget.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "{what} needs about {} of memory, more than the {} this machine can spare (3/4 of the available memory)",
    human_bytes(*bytes),
    human_bytes(*budget as f64)
)]
pub struct OverBudget {
    pub what: String,
    pub bytes: f64,
    pub budget: u64,
}

/// `Err` (naming `what`, the bytes and the budget) when `bytes` exceeds [`memory_budget`] or is not a number.
pub fn check_memory(what: &str, bytes: f64) -> Result<(), OverBudget> {
    let budget = memory_budget();
    if !(bytes <= budget as f64) {
        return Err(OverBudget {
            what: what.to_string(),
            bytes,
            budget,
        });
    }
    Ok(())
}

/// `1.5 GB`-style sizes for messages.
pub fn human_bytes(bytes: f64) -> String {
    let units = ["B", "kB", "MB", "GB", "TB", "PB", "EB"];
    let mut v = bytes;
    let mut u = 0;
    while v >= 1000.0 && u + 1 < units.len() {
        v /= 1000.0;
        u += 1;
    }
    if bytes.is_finite() {
        format!("{v:.1} {}", units[u])
    } else {
        format!("{bytes} B")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn absurd_sizes_are_refused_and_small_ones_pass() {
        assert!(check_memory("a table", 1e6).is_ok());
        let e = check_memory("a table", 1e20).unwrap_err();
        assert_eq!((e.what.as_str(), e.bytes), ("a table", 1e20));
        let message = e.to_string();
        assert!(
            message.contains("a table") && message.contains("100.0 EB"),
            "{message}"
        );
        assert!(check_memory("x", f64::NAN).is_err());
        assert!(check_memory("x", f64::INFINITY).is_err());
    }
}
