//! Progress of a long command, on stderr: a bar on a terminal, and a plain line at a fixed
//! interval otherwise (nohup, Slurm logs, pipes), so a log always shows that work goes on.
//!
//! Both forms compute the rate the same way, items done over the time since the start, and
//! round it; the command's closing summary uses [`Progress::elapsed`] so its figure agrees.

use indicatif::{ProgressBar, ProgressState, ProgressStyle};
use std::io::{IsTerminal as _, Write as _};
use std::time::Instant;

/// Seconds between plain lines when stderr is not a terminal (`SAFEGPT_PROGRESS_SECS`
/// overrides it; 0 prints a line per item). A command shorter than this prints none.
const PLAIN_INTERVAL_S: f64 = 10.0;

/// A rate rounded for people: no decimals from 10 up, one below.
pub(crate) fn rate(per_s: f64) -> String {
    if !per_s.is_finite() {
        "–".into()
    } else if per_s >= 10.0 {
        format!("{per_s:.0}")
    } else {
        format!("{per_s:.1}")
    }
}

enum Sink {
    Quiet,
    Bar(ProgressBar),
    Plain { next_at: f64, every: f64 },
}

/// A progress reporter for `total` items named `unit` (`episodes`, `runs`).
pub(crate) struct Progress {
    sink: Sink,
    started: Instant,
    total: u64,
    unit: &'static str,
    message: String,
    done: u64,
}

impl Progress {
    /// Reports nothing when `quiet`; a bar on a terminal; plain lines otherwise.
    pub(crate) fn new(total: u64, unit: &'static str, quiet: bool) -> Progress {
        let sink = if quiet {
            Sink::Quiet
        } else if std::io::stderr().is_terminal() {
            let bar = ProgressBar::new(total);
            let started = Instant::now();
            let style = ProgressStyle::with_template(&format!(
                "{{bar:30}} {{pos}}/{{len}} {unit}  {{rounded_rate}}/s  eta {{eta}}  {{msg}}"
            ))
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .with_key(
                "rounded_rate",
                move |s: &ProgressState, w: &mut dyn std::fmt::Write| {
                    let t = started.elapsed().as_secs_f64().max(1e-9);
                    let _ = write!(w, "{}", rate(s.pos() as f64 / t));
                },
            );
            bar.set_style(style);
            Sink::Bar(bar)
        } else {
            let every = std::env::var("SAFEGPT_PROGRESS_SECS")
                .ok()
                .and_then(|v| v.parse::<f64>().ok())
                .filter(|v| *v >= 0.0)
                .unwrap_or(PLAIN_INTERVAL_S);
            Sink::Plain {
                next_at: every,
                every,
            }
        };
        Progress {
            sink,
            started: Instant::now(),
            total,
            unit,
            message: String::new(),
            done: 0,
        }
    }

    /// Seconds since the start.
    pub(crate) fn elapsed(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }

    /// Sets the trailing message (the bar shows it; plain lines append it).
    pub(crate) fn set_message(&mut self, message: String) {
        if let Sink::Bar(bar) = &self.sink {
            bar.set_message(message.clone());
        }
        self.message = message;
    }

    /// `done` items are finished (a smaller count than one already shown, from a worker that
    /// reported late, is ignored).
    pub(crate) fn set_position(&mut self, done: u64) {
        if done < self.done {
            return;
        }
        self.done = done;
        let t = self.elapsed();
        match &mut self.sink {
            Sink::Quiet => {}
            Sink::Bar(bar) => bar.set_position(done),
            Sink::Plain { next_at, every } => {
                if *every > 0.0 && t < *next_at {
                    return;
                }
                *next_at = t + *every;
                let pct = 100.0 * done as f64 / self.total.max(1) as f64;
                let per_s = done as f64 / t.max(1e-9);
                let mut line = format!(
                    "progress: {done}/{} {} ({pct:.0} %), {}/s, {:.0} s elapsed",
                    self.total,
                    self.unit,
                    rate(per_s),
                    t
                );
                if !self.message.is_empty() {
                    line.push_str("; ");
                    line.push_str(&self.message);
                }
                let _ = writeln!(std::io::stderr().lock(), "{line}");
            }
        }
    }

    /// Removes the bar.
    pub(crate) fn finish(&self) {
        if let Sink::Bar(bar) = &self.sink {
            bar.finish_and_clear();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::rate;

    #[test]
    fn rates_are_rounded() {
        assert_eq!(rate(179.4208), "179");
        assert_eq!(rate(3.04), "3.0");
        assert_eq!(rate(f64::NAN), "–");
    }
}
