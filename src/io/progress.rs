//! Progress reporting for long runs on stderr: a redrawn bar when stderr is a terminal,
//! plain log lines (every 10 % or 30 s) when it is not (a file, a pipe, a batch job's log).
//!
//! The ETA is the elapsed time per finished point times the points left, shown only once it
//! rests on something ([`eta`]): at least [`ETA_MIN_FRACTION`] of the points done and
//! [`ETA_MIN_ELAPSED`] passed. Before that a report says `ETA -`: the first points of a sweep
//! (cold seeds) are far slower than the rest, and one point in a few seconds extrapolated over
//! a whole sweep said "ETA 1h43m" for a run of about a minute.

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

/// The share of the points that must be done before an ETA is shown.
pub const ETA_MIN_FRACTION: f64 = 0.05;
/// The time that must have passed before an ETA is shown.
pub const ETA_MIN_ELAPSED: Duration = Duration::from_secs(10);

/// Seconds left at the mean rate so far, or `None` while that would mean little: before
/// [`ETA_MIN_FRACTION`] of `planned` is done or [`ETA_MIN_ELAPSED`] has passed, and once
/// everything is done.
pub fn eta(elapsed: Duration, done: usize, planned: usize) -> Option<f64> {
    if done == 0 || done >= planned || elapsed < ETA_MIN_ELAPSED {
        return None;
    }
    if (done as f64) < ETA_MIN_FRACTION * planned as f64 {
        return None;
    }
    let el = elapsed.as_secs_f64();
    Some(el / done as f64 * (planned - done) as f64)
}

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
        let elapsed = self.t0.elapsed();
        let frac = if planned > 0 {
            (done as f64 / planned as f64).min(1.0)
        } else {
            0.0
        };
        let eta = eta(elapsed, done, planned).map_or("-".to_string(), human);
        format!(
            "{}: {done}/{planned} ({:.0} %), {failed} failed, {} elapsed, ETA {eta}",
            self.label,
            100.0 * frac,
            human(elapsed.as_secs_f64())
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
        // Just started: no ETA yet.
        assert!(l.ends_with("ETA -"), "{l}");
        assert_eq!(human(75.0), "1m15s");
        assert_eq!(human(3725.0), "1h02m");
    }

    #[test]
    fn eta_waits_for_a_share_of_the_points_and_ten_seconds() {
        let s = Duration::from_secs;
        // One point of 864 after 7 s would extrapolate to 1h40m: not shown.
        assert_eq!(eta(s(7), 1, 864), None);
        // Past 10 s but below 5 % of the points: not shown.
        assert_eq!(eta(s(30), 43, 864), None);
        // 5 % done but before 10 s: not shown.
        assert_eq!(eta(s(9), 50, 1000), None);
        // Both met: the mean rate so far times the points left.
        let near = |got: Option<f64>, want: f64| got.is_some_and(|g| (g - want).abs() < 1e-9);
        assert!(near(eta(s(10), 50, 1000), 190.0));
        assert!(near(eta(s(60), 432, 864), 60.0));
        // Nothing planned, nothing done, or everything done: none.
        assert_eq!(eta(s(60), 0, 0), None);
        assert_eq!(eta(s(60), 0, 864), None);
        assert_eq!(eta(s(60), 864, 864), None);
        let p = Progress::with_terminal("boundary", false);
        assert!(p.line(1, 864, 0).ends_with("ETA -"));
    }
}
