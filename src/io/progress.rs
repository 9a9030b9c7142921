//! Progress reporting for long runs on stderr: a redrawn bar when stderr is a terminal,
//! plain log lines (every 10 % or 30 s) when it is not (a file, a pipe, a batch job's log).

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

/// A progress reporter; call [`update`](Self::update) after every finished point.
#[derive(Debug)]
pub struct Progress {
    label: String,
    tty: bool,
    t0: Instant,
    last: Option<Instant>,
    last_decile: usize,
    drawn: bool,
}

impl Progress {
    /// A reporter whose lines start with `label`; draws a bar when stderr is a terminal.
    pub fn new(label: &str) -> Self {
        Progress::with_terminal(label, std::io::stderr().is_terminal())
    }

    /// As [`new`](Self::new), choosing the bar (`tty`) or log lines explicitly.
    pub fn with_terminal(label: &str, tty: bool) -> Self {
        Progress {
            label: label.to_string(),
            tty,
            t0: Instant::now(),
            last: None,
            last_decile: 0,
            drawn: false,
        }
    }

    /// The text of one report: points done of planned, failures, elapsed time and ETA.
    pub fn line(&self, done: usize, planned: usize, failed: usize) -> String {
        let el = self.t0.elapsed().as_secs_f64();
        let frac = if planned > 0 {
            (done as f64 / planned as f64).min(1.0)
        } else {
            0.0
        };
        let eta = if done > 0 && done < planned {
            format!("ETA {}", human(el / done as f64 * (planned - done) as f64))
        } else {
            "ETA -".to_string()
        };
        format!(
            "{}: {done}/{planned} ({:.0} %), {failed} failed, {} elapsed, {eta}",
            self.label,
            100.0 * frac,
            human(el)
        )
    }

    /// Report progress (rate-limited: 10 redraws per second on a terminal; a log line per
    /// tenth of the run or per 30 s otherwise).
    pub fn update(&mut self, done: usize, planned: usize, failed: usize) {
        let now = Instant::now();
        if self.tty {
            if self
                .last
                .is_some_and(|t| now - t < Duration::from_millis(100))
                && done < planned
            {
                return;
            }
            let frac = if planned > 0 {
                (done as f64 / planned as f64).min(1.0)
            } else {
                0.0
            };
            let width = 24;
            let full = (frac * width as f64).round() as usize;
            let bar: String = "#".repeat(full) + &".".repeat(width - full);
            let mut e = std::io::stderr().lock();
            let _ = write!(e, "\r[{bar}] {}\x1b[K", self.line(done, planned, failed));
            let _ = e.flush();
            self.drawn = true;
        } else {
            let decile = (done * 10).checked_div(planned).unwrap_or(0);
            let due = self.last.is_none_or(|t| now - t >= Duration::from_secs(30));
            if decile > self.last_decile || due {
                self.last_decile = decile;
                eprintln!("{}", self.line(done, planned, failed));
            } else {
                return;
            }
        }
        self.last = Some(now);
    }

    /// End the bar's line (call before printing anything else to stderr).
    pub fn finish(&mut self) {
        if self.tty && self.drawn {
            eprintln!();
            self.drawn = false;
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.finish();
    }
}

fn human(s: f64) -> String {
    if !s.is_finite() {
        "-".into()
    } else if s < 60.0 {
        format!("{s:.1} s")
    } else if s < 3600.0 {
        format!("{}m{:02}s", (s / 60.0) as u64, (s % 60.0) as u64)
    } else {
        format!(
            "{}h{:02}m",
            (s / 3600.0) as u64,
            ((s % 3600.0) / 60.0) as u64
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_report_counts_and_times() {
        let p = Progress::with_terminal("boundary", false);
        let l = p.line(5, 20, 1);
        assert!(l.starts_with("boundary: 5/20 (25 %), 1 failed, "), "{l}");
        assert!(l.contains("ETA"), "{l}");
        assert!(p.line(20, 20, 0).ends_with("ETA -"));
        assert_eq!(human(75.0), "1m15s");
        assert_eq!(human(3725.0), "1h02m");
    }
}
