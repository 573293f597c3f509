//! The terminal progress bar behind [`crate::util::progress::Progress`].

use crate::util::progress::Progress;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;

/// An indicatif bar with ETA, hidden when `quiet` (`--json`) or when stderr is not a terminal.
pub struct Bar {
    bar: ProgressBar,
    scale: f64,
}

impl Bar {
    /// A bar whose units are labelled `unit` (e.g. "steps", "tau_f").
    pub fn new(quiet: bool, unit: &str) -> Self {
        let bar = ProgressBar::new(1000);
        if quiet || !std::io::stderr().is_terminal() {
            bar.set_draw_target(ProgressDrawTarget::hidden());
        }
        let template = format!(
            "{{spinner}} [{{elapsed_precise}}] {{bar:40.cyan/blue}} {{percent:>3}}% ({unit}) ETA {{eta}} {{msg}}"
        );
        if let Ok(style) = ProgressStyle::with_template(&template) {
            bar.set_style(style.progress_chars("=> "));
        }
        Bar { bar, scale: 1.0 }
    }
}

impl Progress for Bar {
    fn set_total(&mut self, total: f64) {
        self.scale = if total > 0.0 { 1000.0 / total } else { 1.0 };
    }
    fn update(&mut self, done: f64, message: &str) {
        self.bar
            .set_position((done * self.scale).clamp(0.0, 1000.0) as u64);
        self.bar.set_message(message.to_string());
    }
    fn finish(&mut self) {
        self.bar.finish_and_clear();
    }
}
