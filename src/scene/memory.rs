//! Memory: how much is available, and the share of it each part of a scene takes.

use std::cell::Cell;
use std::path::Path;

use crate::error::{Error, Result};

/// What is assumed when neither `/proc/meminfo` nor a cgroup limit can be read.
const FALLBACK: u64 = 16 << 30;

/// The environment variable that limits the memory raylit plans to use.
const LIMIT: &str = "RAYLIT_MEMORY_LIMIT";

/// Bytes of memory the process may still allocate: the least of the kernel's
/// `MemAvailable`, the room left under the process's cgroup (v2) memory limit, and
/// `RAYLIT_MEMORY_LIMIT` (bytes, or with a `K`, `M`, `G` or `T` suffix, binary
/// units; empty is the same as unset, anything else is an error); 16 GiB when none of
/// them can be read.
pub fn available_memory() -> Result<u64> {
    Ok([meminfo(), cgroup(), from_env()?]
        .into_iter()
        .flatten()
        .min()
        .unwrap_or(FALLBACK))
}

fn meminfo() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kib.checked_mul(1024)
}

fn cgroup() -> Option<u64> {
    let own = std::fs::read_to_string("/proc/self/cgroup").ok()?;
    let rel = own.lines().find_map(|l| l.strip_prefix("0::"))?;
    let dir = Path::new("/sys/fs/cgroup").join(rel.trim().trim_start_matches('/'));
    let read = |name: &str| -> Option<u64> {
        std::fs::read_to_string(dir.join(name))
            .ok()?
            .trim()
            .parse()
            .ok()
    };
    let max = read("memory.max")?;
    Some(max.saturating_sub(read("memory.current").unwrap_or(0)))
}

fn from_env() -> Result<Option<u64>> {
    match std::env::var_os(LIMIT) {
        None => Ok(None),
        Some(v) if v.is_empty() => Ok(None),
        Some(v) => v
            .to_str()
            .and_then(parse_size)
            .map(Some)
            .ok_or_else(|| Error::Environment {
                variable: LIMIT.into(),
                message: format!(
                    "expected a number of bytes, optionally with a K, M, G or T suffix \
                     (binary units), e.g. 512M or 2G; got {v:?}"
                ),
            }),
    }
}

/// `123`, `64K`, `512M`, `2G`, `1T` (also `2GiB`, `2gb`): bytes, binary units; beyond
/// `u64::MAX`, `u64::MAX`.
pub(super) fn parse_size(s: &str) -> Option<u64> {
    let s = s.trim();
    let digits = s.find(|c: char| !c.is_ascii_digit()).unwrap_or(s.len());
    if digits == 0 {
        return None;
    }
    // Digits only: parsing fails only by overflow.
    let n: u64 = s[..digits].parse().unwrap_or(u64::MAX);
    let shift = match s[digits..].trim().to_ascii_lowercase().as_str() {
        "" | "b" => 0,
        "k" | "kb" | "kib" => 10,
        "m" | "mb" | "mib" => 20,
        "g" | "gb" | "gib" => 30,
        "t" | "tb" | "tib" => 40,
        _ => return None,
    };
    Some(n.saturating_mul(1 << shift))
}

/// `n` bytes for people: `512 bytes`, `1.5 KiB`, `20.0 GiB`.
#[must_use]
pub fn bytes_text(n: u64) -> String {
    const UNITS: [&str; 5] = ["KiB", "MiB", "GiB", "TiB", "PiB"];
    if n < 1024 {
        return format!("{n} bytes");
    }
    let mut x = n as f64 / 1024.0;
    let mut unit = 0;
    while x >= 1024.0 && unit + 1 < UNITS.len() {
        x /= 1024.0;
        unit += 1;
    }
    format!("{x:.1} {}", UNITS[unit])
}

/// The memory left for the parts of a scene still to be loaded.
#[derive(Debug)]
pub struct MemoryBudget {
    remaining: Cell<u64>,
}

impl MemoryBudget {
    pub fn new(bytes: u64) -> Self {
        MemoryBudget {
            remaining: Cell::new(bytes),
        }
    }

    pub fn remaining(&self) -> u64 {
        self.remaining.get()
    }

    /// Sets `bytes` aside for what was just loaded.
    pub fn take(&self, bytes: u64) {
        self.remaining
            .set(self.remaining.get().saturating_sub(bytes));
    }
}
