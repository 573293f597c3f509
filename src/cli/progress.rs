//! The progress display behind [`crate::util::progress::Progress`]: an indicatif bar on a
//! terminal; off a terminal (Slurm, nohup, a pipe) one plain line on stderr at each phase's start,
//! every `--log-interval` seconds (30 by default) and at the end, so a batch log shows the
//! run's life.

use crate::util::progress::Progress;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::{IsTerminal, Write};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// Seconds between two log lines off a terminal (f64 bits); set once from `--log-interval`.
static LOG_INTERVAL: AtomicU64 = AtomicU64::new(0x403E_0000_0000_0000); // 30.0

/// The default seconds between two log lines off a terminal.
pub const DEFAULT_LOG_INTERVAL: f64 = 30.0;

/// Sets the seconds between two log lines off a terminal for every [`Bar`] made afterwards.
pub fn set_log_interval(seconds: f64) {
    LOG_INTERVAL.store(seconds.max(0.0).to_bits(), Ordering::Relaxed);
}

fn log_interval() -> f64 {
    f64::from_bits(LOG_INTERVAL.load(Ordering::Relaxed))
}

/// The plain-line log of a [`Bar`] off a terminal.
struct Log {
    out: Box<dyn Write + Send>,
    interval: Duration,
    start: Instant,
    last: Option<Instant>,
    /// Steps and time of the last line, for the step rate since then.
    last_steps: Option<(u64, Instant)>,
}

/// A progress display: a bar with ETA on a terminal, log lines elsewhere, nothing when `quiet`.
pub struct Bar {
    bar: ProgressBar,
    log: Option<Log>,
    scale: f64,
    unit: String,
    phase: String,
    total: f64,
    done: f64,
    message: String,
    phase_start: Instant,
    /// The progress and time of the phase's first update: a run resumed from a checkpoint
    /// starts its phase part-way, and its ETA is the rate since then, not since zero.
    origin: Option<(f64, Instant)>,
    steps: Option<u64>,
}

/// Seconds left at the rate since the origin: `elapsed` seconds took the phase from `done0` to
/// `done` of `total`; NaN (shown as "?") until some progress was made since the origin.
fn remaining_seconds(done0: f64, done: f64, total: f64, elapsed: f64) -> f64 {
    let made = done - done0;
    if made > 0.0 && total > done {
        elapsed * (total - done) / made
    } else if total > 0.0 && done >= total {
        0.0
    } else {
        f64::NAN
    }
}

fn hms(s: f64) -> String {
    if !s.is_finite() {
        return "?".into();
    }
    let s = s.max(0.0).round() as u64;
    if s >= 3600 {
        format!("{}h{:02}m{:02}s", s / 3600, (s / 60) % 60, s % 60)
    } else if s >= 60 {
        format!("{}m{:02}s", s / 60, s % 60)
    } else {
        format!("{s}s")
    }
}

impl Bar {
    /// A display whose units are labelled `unit` (e.g. "steps", "tau_f") until a phase names
    /// its own: a bar on a terminal (none when `quiet`, `--json`), log lines on stderr
    /// otherwise, `--json` or not (the JSON goes to stdout, so a batch job's log still shows
    /// the run's life).
    pub fn new(quiet: bool, unit: &str) -> Self {
        let terminal = std::io::stderr().is_terminal();
        let log = (!terminal).then(|| Box::new(std::io::stderr()) as Box<dyn Write + Send>);
        Self::with(quiet || !terminal, log, log_interval(), unit)
    }

    /// A display that writes its log lines to `out` every `interval` seconds (no bar).
    pub fn logging_to(out: Box<dyn Write + Send>, interval: f64, unit: &str) -> Self {
        Self::with(true, Some(out), interval, unit)
    }

    fn with(hidden: bool, log: Option<Box<dyn Write + Send>>, interval: f64, unit: &str) -> Self {
        let bar = ProgressBar::new(1000);
        if hidden {
            bar.set_draw_target(ProgressDrawTarget::hidden());
        }
        let template = "{spinner} [{elapsed_precise}] {prefix} {bar:40.cyan/blue} {percent:>3}% ETA {eta} {msg}";
        if let Ok(style) = ProgressStyle::with_template(template) {
            bar.set_style(style.progress_chars("=> "));
        }
        let now = Instant::now();
        let b = Bar {
            bar,
            log: log.map(|out| Log {
                out,
                interval: Duration::from_secs_f64(interval.max(0.0)),
                start: now,
                last: None,
                last_steps: None,
            }),
            scale: 1.0,
            unit: unit.to_string(),
            phase: String::new(),
            total: 0.0,
            done: 0.0,
            message: String::new(),
            phase_start: now,
            origin: None,
            steps: None,
        };
        b.set_prefix();
        b
    }

    fn set_prefix(&self) {
        let p = if self.phase.is_empty() {
            format!("({})", self.unit)
        } else {
            format!("{} ({})", self.phase, self.unit)
        };
        self.bar.set_prefix(p);
    }

    /// Fraction of the phase done, in [0, 1].
    fn fraction(&self) -> f64 {
        if self.total > 0.0 {
            (self.done / self.total).clamp(0.0, 1.0)
        } else {
            0.0
        }
    }

    /// One log line now: phase, progress in the phase's units, step rate, ETA, message.
    fn log_line(&mut self, event: &str) {
        let fraction = self.fraction();
        let now = Instant::now();
        let (done0, t0) = self.origin.unwrap_or((0.0, self.phase_start));
        let eta = remaining_seconds(
            done0,
            self.done,
            self.total,
            now.duration_since(t0).as_secs_f64(),
        );
        let Some(log) = self.log.as_mut() else {
            return;
        };
        let mut line = format!("gtab [{}]", hms(log.start.elapsed().as_secs_f64()));
        if !self.phase.is_empty() {
            line.push_str(&format!(" {}", self.phase));
        }
        if self.total > 0.0 {
            line.push_str(&format!(
                " {event}: {:.3} of {:.3} {} ({:.1} %)",
                self.done,
                self.total,
                self.unit,
                100.0 * fraction
            ));
        } else {
            line.push_str(&format!(" {event}: {:.3} {}", self.done, self.unit));
        }
        if let Some(s) = self.steps {
            if let Some((s0, t0)) = log.last_steps {
                let dt = now.duration_since(t0).as_secs_f64();
                if dt > 0.0 && s >= s0 {
                    line.push_str(&format!(", {:.1} steps/s", (s - s0) as f64 / dt));
                }
            }
            log.last_steps = Some((s, now));
        }
        if event != "done" {
            line.push_str(&format!(", ETA {}", hms(eta)));
        }
        if !self.message.is_empty() {
            line.push_str(&format!(", {}", self.message));
        }
        line.push('\n');
        // A log that cannot be written must not stop the run.
        let _ = log.out.write_all(line.as_bytes());
        let _ = log.out.flush();
        log.last = Some(now);
    }
}

impl Progress for Bar {
    fn set_total(&mut self, total: f64) {
        self.total = total.max(0.0);
        self.scale = if total > 0.0 { 1000.0 / total } else { 1.0 };
    }

    fn phase(&mut self, name: &str, total: f64, unit: &str) {
        if self.bar.is_finished() {
            let hidden = self.bar.is_hidden();
            self.bar = ProgressBar::with_draw_target(
                Some(1000),
                if hidden {
                    ProgressDrawTarget::hidden()
                } else {
                    ProgressDrawTarget::stderr()
                },
            );
            let template = "{spinner} [{elapsed_precise}] {prefix} {bar:40.cyan/blue} {percent:>3}% ETA {eta} {msg}";
            if let Ok(style) = ProgressStyle::with_template(template) {
                self.bar.set_style(style.progress_chars("=> "));
            }
        }
        self.phase = name.to_string();
        self.unit = unit.to_string();
        self.set_total(total);
        self.done = 0.0;
        self.message.clear();
        self.phase_start = Instant::now();
        self.origin = None;
        self.bar.set_position(0);
        self.bar.reset_eta();
        self.set_prefix();
        self.log_line("start");
    }

    fn update(&mut self, done: f64, message: &str) {
        self.done = done;
        self.message = message.to_string();
        self.bar
            .set_position((done * self.scale).clamp(0.0, 1000.0) as u64);
        if self.origin.is_none() {
            // the bar's own ETA estimate, too, starts from where a resumed run stands
            self.origin = Some((done, Instant::now()));
            self.bar.reset_eta();
        }
        self.bar.set_message(message.to_string());
        let due = match &self.log {
            Some(log) => log.last.is_none_or(|t| t.elapsed() >= log.interval),
            None => false,
        };
        if due {
            self.log_line("at");
        }
    }

    fn steps(&mut self, steps: u64) {
        self.steps = Some(steps);
    }

    fn finish(&mut self) {
        self.bar.finish_and_clear();
        if self.log.is_some() {
            self.log_line("done");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::{Arc, Mutex};

    #[derive(Clone, Default)]
    struct Shared(Arc<Mutex<Vec<u8>>>);
    impl Write for Shared {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn off_a_terminal_each_phase_logs_its_own_length_and_eta() {
        let out = Shared::default();
        let mut bar = Bar::logging_to(Box::new(out.clone()), 0.0, "steps");
        bar.phase("hold", 2.0, "eddy times");
        bar.steps(10);
        bar.update(0.5, "holding");
        bar.phase("released", 60.0, "tau_f");
        bar.steps(30);
        bar.update(15.0, "N_c = 600");
        bar.finish();
        let text = String::from_utf8(out.0.lock().unwrap().clone()).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 5, "{text}");
        assert!(
            lines[0].contains("hold start: 0.000 of 2.000 eddy times (0.0 %)"),
            "{text}"
        );
        assert!(
            lines[1].contains("hold at: 0.500 of 2.000 eddy times (25.0 %)"),
            "{text}"
        );
        assert!(
            lines[1].contains("ETA") && lines[1].ends_with("holding"),
            "{text}"
        );
        assert!(
            lines[3].contains("released at: 15.000 of 60.000 tau_f (25.0 %)"),
            "{text}"
        );
        assert!(
            lines[3].contains("steps/s") && lines[3].contains("N_c = 600"),
            "{text}"
        );
        assert!(
            lines[4].contains("released done") && !lines[4].contains("ETA"),
            "{text}"
        );
    }

    #[test]
    fn a_resumed_phase_estimates_its_eta_from_its_own_progress() {
        // resumed at 52 of 150 tau_f, one tau_f in 30 s: 97 tau_f left at that rate
        let eta = remaining_seconds(52.0, 53.0, 150.0, 30.0);
        assert!((eta - 2910.0).abs() < 1e-9, "{eta}");
        // from zero it is the plain rate
        assert!((remaining_seconds(0.0, 25.0, 100.0, 10.0) - 30.0).abs() < 1e-12);
        // no progress yet since the origin: unknown, shown as "?"
        assert!(remaining_seconds(52.0, 52.0, 150.0, 30.0).is_nan());
        assert_eq!(hms(remaining_seconds(52.0, 52.0, 150.0, 30.0)), "?");
        // done: nothing left
        assert_eq!(remaining_seconds(10.0, 150.0, 150.0, 5.0), 0.0);
    }

    #[test]
    fn log_lines_wait_for_the_interval() {
        let out = Shared::default();
        let mut bar = Bar::logging_to(Box::new(out.clone()), 3600.0, "s");
        bar.set_total(10.0);
        for i in 0..100 {
            bar.update(i as f64 * 0.1, "");
        }
        let text = String::from_utf8(out.0.lock().unwrap().clone()).unwrap();
        // the first update logs, the rest fall within the hour
        assert_eq!(text.lines().count(), 1, "{text}");
    }
}
