//! What machine a benchmark ran on, as Linux describes it.
//!
//! A throughput figure on a shared virtual machine depends on the host as well as the hour: two
//! sessions of this project, the second on a new virtual machine of the same kind, ran the same
//! step code and saw B (50,784 elements, 36 MB of arrays) cost 1.64× and 1.21× B-short per
//! contact, while B-short (17.5 MB) cost the same in both, and neither log could say which host
//! it was. So `scmflow bench` prints and records the processor and its last-level cache.

use serde::Serialize;

/// The processor and caches of this machine, where Linux tells them (None where it does not).
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Machine {
    /// `model name` of the first processor in `/proc/cpuinfo`.
    pub cpu_model: Option<String>,
    /// Logical processors this process may run on (fewer than the machine's under `taskset`).
    pub logical_cpus: usize,
    /// Logical processors the machine has online (`/sys/devices/system/cpu/online`).
    pub online_cpus: Option<usize>,
    /// Size of the last-level cache seen by cpu0 \[bytes\], and its level.
    pub last_level_cache: Option<Cache>,
}

/// One cache of `/sys/devices/system/cpu/cpu0/cache/index*`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Cache {
    /// 1, 2, 3, …
    pub level: u32,
    /// Size \[bytes\].
    pub bytes: u64,
}

impl Machine {
    /// This machine, read from `/proc/cpuinfo` and `/sys` (every part optional: a missing file
    /// leaves its field None rather than failing a benchmark).
    pub fn this() -> Machine {
        let cpu_model = std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|t| cpu_model(&t));
        let mut caches = Vec::new();
        let base = std::path::Path::new("/sys/devices/system/cpu/cpu0/cache");
        if let Ok(entries) = std::fs::read_dir(base) {
            for e in entries.flatten() {
                let read = |f: &str| std::fs::read_to_string(e.path().join(f)).ok();
                let (Some(level), Some(size)) = (read("level"), read("size")) else {
                    continue;
                };
                if read("type").is_some_and(|t| t.trim() == "Instruction") {
                    continue;
                }
                if let (Ok(level), Some(bytes)) = (level.trim().parse(), cache_size(&size)) {
                    caches.push(Cache { level, bytes });
                }
            }
        }
        let online_cpus = std::fs::read_to_string("/sys/devices/system/cpu/online")
            .ok()
            .and_then(|t| cpu_list_len(&t));
        Machine {
            cpu_model,
            logical_cpus: crate::study::machine_cores(),
            online_cpus,
            last_level_cache: last_level(&caches),
        }
    }

    /// One line for a log: `AMD EPYC, 2 logical CPUs, L3 32 MiB`; `AMD EPYC, 2 logical CPUs
    /// (1 allowed to this process), L3 32 MiB` under `taskset -c 0`.
    pub fn describe(&self) -> String {
        let plural = |n: usize| if n == 1 { "" } else { "s" };
        let cpus = match self.online_cpus {
            Some(online) if online != self.logical_cpus => format!(
                "{online} logical CPU{} ({} allowed to this process)",
                plural(online),
                self.logical_cpus
            ),
            _ => format!(
                "{} logical CPU{}",
                self.logical_cpus,
                plural(self.logical_cpus)
            ),
        };
        let mut s = format!(
            "{}, {cpus}",
            self.cpu_model.as_deref().unwrap_or("processor unknown")
        );
        match self.last_level_cache {
            Some(c) if c.bytes % (1 << 20) == 0 => {
                s += &format!(", L{} {} MiB", c.level, c.bytes >> 20)
            }
            Some(c) => s += &format!(", L{} {} KiB", c.level, c.bytes >> 10),
            None => s += ", last-level cache unknown",
        }
        s
    }
}

/// The `model name` of the first processor listed in a `/proc/cpuinfo` text.
pub fn cpu_model(cpuinfo: &str) -> Option<String> {
    cpuinfo.lines().find_map(|l| {
        let (key, value) = l.split_once(':')?;
        (key.trim() == "model name" && !value.trim().is_empty()).then(|| value.trim().to_string())
    })
}

/// How many processors a CPU list as `/sys` writes it names (`0-1`, `0,2-5`); None for
/// anything else (an empty list, a range that runs backwards, a word).
pub fn cpu_list_len(text: &str) -> Option<usize> {
    let t = text.trim();
    if t.is_empty() {
        return None;
    }
    let mut n = 0usize;
    for part in t.split(',') {
        let (lo, hi) = part.split_once('-').unwrap_or((part, part));
        let (lo, hi): (usize, usize) = (lo.parse().ok()?, hi.parse().ok()?);
        n = n.checked_add(hi.checked_sub(lo)? + 1)?;
    }
    Some(n)
}

/// A cache size as `/sys` writes it (`32768K`, `1M`, `512`) in bytes; None for anything else.
pub fn cache_size(text: &str) -> Option<u64> {
    let t = text.trim();
    let (digits, unit) = match t.as_bytes().last()? {
        b'K' | b'k' => (&t[..t.len() - 1], 1u64 << 10),
        b'M' | b'm' => (&t[..t.len() - 1], 1 << 20),
        b'G' | b'g' => (&t[..t.len() - 1], 1 << 30),
        _ => (t, 1),
    };
    digits.parse::<u64>().ok()?.checked_mul(unit)
}

/// The cache of the highest level (the largest of them, should one level list several).
pub fn last_level(caches: &[Cache]) -> Option<Cache> {
    caches.iter().copied().max_by_key(|c| (c.level, c.bytes))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cache_sizes_as_sys_writes_them() {
        assert_eq!(cache_size("32768K\n"), Some(32 << 20));
        assert_eq!(cache_size("1M"), Some(1 << 20));
        assert_eq!(cache_size("512"), Some(512));
        assert_eq!(cache_size(" 48K "), Some(48 << 10));
        for bad in ["", "K", "12Q", "-4K", "1.5M", "99999999999999999999G"] {
            assert_eq!(cache_size(bad), None, "{bad:?}");
        }
    }

    #[test]
    fn cpu_lists_as_sys_writes_them() {
        assert_eq!(cpu_list_len("0-1\n"), Some(2));
        assert_eq!(cpu_list_len("0"), Some(1));
        assert_eq!(cpu_list_len("0,2-5,7"), Some(6));
        for bad in ["", "\n", "3-1", "0-", "-1", "a", "0,,1", "0-1-2"] {
            assert_eq!(cpu_list_len(bad), None, "{bad:?}");
        }
    }

    #[test]
    fn the_first_model_name_is_the_processor() {
        let text = "processor\t: 0\nvendor_id\t: AuthenticAMD\nmodel name\t: AMD EPYC\n\n\
                    processor\t: 1\nmodel name\t: something else\n";
        assert_eq!(cpu_model(text).as_deref(), Some("AMD EPYC"));
        assert_eq!(cpu_model("processor\t: 0\nmodel name\t:   \n"), None);
        assert_eq!(cpu_model(""), None);
    }

    #[test]
    fn the_last_level_is_the_highest() {
        let c = |level, bytes| Cache { level, bytes };
        let caches = [
            c(1, 32 << 10),
            c(3, 32 << 20),
            c(2, 512 << 10),
            c(1, 32 << 10),
        ];
        assert_eq!(last_level(&caches), Some(c(3, 32 << 20)));
        assert_eq!(last_level(&[]), None);
        let m = Machine {
            cpu_model: Some("AMD EPYC".into()),
            logical_cpus: 2,
            online_cpus: Some(2),
            last_level_cache: Some(c(3, 32 << 20)),
        };
        assert_eq!(m.describe(), "AMD EPYC, 2 logical CPUs, L3 32 MiB");
        let pinned = Machine {
            logical_cpus: 1,
            ..m
        };
        assert_eq!(
            pinned.describe(),
            "AMD EPYC, 2 logical CPUs (1 allowed to this process), L3 32 MiB"
        );
        let m = Machine {
            cpu_model: None,
            logical_cpus: 1,
            online_cpus: None,
            last_level_cache: Some(c(2, 1536 << 10)),
        };
        assert_eq!(
            m.describe(),
            "processor unknown, 1 logical CPU, L2 1536 KiB"
        );
    }

    #[test]
    fn this_machine_is_read_where_linux_tells_it() {
        let m = Machine::this();
        assert!(m.logical_cpus >= 1);
        if std::path::Path::new("/sys/devices/system/cpu/online").exists() {
            assert!(m.online_cpus.is_some_and(|n| n >= m.logical_cpus), "{m:?}");
        }
        let names_a_model = std::fs::read_to_string("/proc/cpuinfo").is_ok_and(|t| {
            t.lines()
                .any(|l| l.starts_with("model name") && l.contains(": "))
        });
        assert_eq!(m.cpu_model.is_some(), names_a_model, "{m:?}");
        let l3 = std::path::Path::new("/sys/devices/system/cpu/cpu0/cache/index3/size").exists();
        if l3 {
            assert_eq!(m.last_level_cache.map(|c| c.level), Some(3), "{m:?}");
        }
    }
}
