//! What the host took from a timing: the process's CPU time and the share of the machine's
//! CPU time the hypervisor gave to other guests ("steal", the eighth field of the `cpu` line
//! of `/proc/stat`).
//!
//! On a shared virtual machine the same binary's wall time moves by tens of per cent from one
//! minute to the next while the steal share goes from 0 to more than half; a wall time is a
//! measurement of the code only where the steal over it was small. Timings therefore carry
//! the steal fraction of their own interval, and the CPU seconds the process got, so that a
//! reader can tell a slower code from a busier host. Both come from Linux's `/proc`; elsewhere
//! they are unknown (None), never a made-up value.

/// Clock ticks per second of the times in `/proc` (USER_HZ, fixed at 100 by the Linux ABI on
/// every architecture the crate builds for).
const USER_HZ: f64 = 100.0;

/// A reading of the process's CPU time and of the machine's CPU-time counters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HostSample {
    /// User + system CPU seconds of this process (all its threads), if known.
    pub cpu_seconds: Option<f64>,
    /// The machine's CPU ticks: (steal, total of user .. steal), if known.
    pub ticks: Option<(u64, u64)>,
}

impl HostSample {
    /// Reads the counters now.
    pub fn now() -> Self {
        let read = |p: &str| std::fs::read_to_string(p).ok();
        HostSample {
            cpu_seconds: read("/proc/self/stat").and_then(|s| process_cpu_seconds(&s)),
            ticks: read("/proc/stat").and_then(|s| steal_ticks(&s)),
        }
    }

    /// What happened between `self` (earlier) and `later`.
    pub fn until(&self, later: &HostSample) -> HostInterval {
        let cpu_seconds = match (self.cpu_seconds, later.cpu_seconds) {
            (Some(a), Some(b)) if b >= a => Some(b - a),
            _ => None,
        };
        let steal_fraction = match (self.ticks, later.ticks) {
            (Some((s0, t0)), Some((s1, t1))) if t1 > t0 && s1 >= s0 => {
                Some((s1 - s0) as f64 / (t1 - t0) as f64)
            }
            _ => None,
        };
        HostInterval {
            cpu_seconds,
            steal_fraction,
        }
    }
}

/// The process's CPU seconds and the host's steal fraction over an interval.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct HostInterval {
    /// User + system CPU seconds the process got.
    pub cpu_seconds: Option<f64>,
    /// Stolen ticks over all ticks of the machine's CPUs (0: the host took nothing; None: no
    /// counters, or no tick passed). Serialised as `host_steal_fraction`.
    #[serde(rename = "host_steal_fraction")]
    pub steal_fraction: Option<f64>,
}

impl HostInterval {
    /// "CPU 123.4 s, host steal 12 %" (the parts that are known).
    pub fn describe(&self) -> String {
        let cpu = self
            .cpu_seconds
            .map_or("CPU time unknown".to_string(), |c| format!("CPU {c:.1} s"));
        let steal = self
            .steal_fraction
            .map_or("host steal unknown".to_string(), |s| {
                format!("host steal {:.0} %", 100.0 * s)
            });
        format!("{cpu}, {steal}")
    }
}

/// utime + stime of a `/proc/PID/stat` line, in seconds. The command name (field 2) is in
/// parentheses and may hold spaces, so the fields are counted after its closing parenthesis.
pub fn process_cpu_seconds(stat: &str) -> Option<f64> {
    let rest = &stat[stat.rfind(')')? + 1..];
    // after ")": state (field 3), ... utime is field 14, stime field 15
    let mut f = rest.split_whitespace().skip(11);
    let utime: u64 = f.next()?.parse().ok()?;
    let stime: u64 = f.next()?.parse().ok()?;
    Some((utime + stime) as f64 / USER_HZ)
}

/// (steal, user + nice + system + idle + iowait + irq + softirq + steal) of the aggregate
/// `cpu` line of `/proc/stat` (guest time is already counted in user).
pub fn steal_ticks(stat: &str) -> Option<(u64, u64)> {
    let line = stat.lines().find(|l| l.starts_with("cpu "))?;
    let v: Vec<u64> = line
        .split_whitespace()
        .skip(1)
        .take(8)
        .map(|x| x.parse().ok())
        .collect::<Option<_>>()?;
    (v.len() == 8).then(|| (v[7], v.iter().sum()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn process_cpu_time_is_utime_plus_stime_whatever_the_command_name() {
        // a command name with a space and a parenthesis, as the kernel writes it
        let stat = "12237 (gtab (x) y) R 1 12237 1 0 -1 4194304 100 0 0 0 120931 3588 0 0 20 0 3 0";
        assert_eq!(
            process_cpu_seconds(stat),
            Some((120_931 + 3588) as f64 / 100.0)
        );
        assert_eq!(process_cpu_seconds("12 (a) R 1 2"), None);
        assert_eq!(process_cpu_seconds("no parenthesis"), None);
    }

    #[test]
    fn steal_is_the_eighth_counter_of_the_cpu_line() {
        let stat = "cpu  100 5 20 800 3 1 2 69 0 0\ncpu0 50 2 10 400 1 0 1 36 0 0\nintr 1\n";
        assert_eq!(steal_ticks(stat), Some((69, 1000)));
        assert_eq!(steal_ticks("cpu0 1 2 3 4 5 6 7 8\n"), None);
        assert_eq!(steal_ticks("cpu  1 2 3\n"), None);
    }

    #[test]
    fn an_interval_is_the_difference_and_unknown_stays_unknown() {
        let a = HostSample {
            cpu_seconds: Some(10.0),
            ticks: Some((100, 1000)),
        };
        let b = HostSample {
            cpu_seconds: Some(14.5),
            ticks: Some((400, 2000)),
        };
        let i = a.until(&b);
        assert_eq!(i.cpu_seconds, Some(4.5));
        assert_eq!(i.steal_fraction, Some(0.3));
        assert_eq!(i.describe(), "CPU 4.5 s, host steal 30 %");
        // no tick between the readings, or no counters: unknown, not 0 or NaN
        assert_eq!(a.until(&a).steal_fraction, None);
        let none = HostSample {
            cpu_seconds: None,
            ticks: None,
        };
        assert_eq!(none.until(&b), HostInterval::default());
        assert_eq!(
            HostInterval::default().describe(),
            "CPU time unknown, host steal unknown"
        );
    }

    #[test]
    fn this_machine_reads_its_own_counters() {
        if !std::path::Path::new("/proc/self/stat").exists() {
            return;
        }
        let a = HostSample::now();
        // burn a little CPU so that the process's time can only grow
        let mut x = 0.0f64;
        for i in 0..2_000_000 {
            x += (i as f64).sqrt();
        }
        assert!(x > 0.0);
        let b = HostSample::now();
        let i = a.until(&b);
        assert!(i.cpu_seconds.is_some_and(|c| c >= 0.0));
        if let Some(s) = i.steal_fraction {
            assert!((0.0..=1.0).contains(&s), "{s}");
        }
    }
}
