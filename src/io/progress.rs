//! Progress reporting for long runs on stderr: a redrawn bar when stderr is a terminal,
//! plain log lines (every 10 % or 30 s) when it is not (a file, a pipe, a batch job's log).
//!
//! The ETA is the elapsed time per finished point times the points left, shown only once it
//! rests on something ([`eta`]): at least [`ETA_MIN_FRACTION`] of the points done and
//! [`ETA_MIN_ELAPSED`] passed. Before that a report says `ETA -`: the first points of a sweep
//! (cold seeds) are far slower than the rest, and one point in a few seconds extrapolated over
//! a whole sweep said "ETA 1h43m" for a run of about a minute.
//!
//! Where rows and work differ, [`Progress::update_solves`] bases the ETA on the solves done
//! and left instead of the rows: a boundary sweep records its mirror copies at once, and
//! counting them as work made the demo's estimate two to three times too long.
//!
//! The rate is taken from the first report on, not from the start: what comes before the
//! first finished point (building the model, the seeds, a cold first solve) is no guide to
//! the rest. On the demo this took the estimate at 10 % from 1.5 times the time left to 1.13
//! times (docs/notes/2026-12-23-measurements.md).

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

/// The share of the points that must be done before an ETA is shown.
pub const ETA_MIN_FRACTION: f64 = 0.05;
/// The time that must have passed since the first report before an ETA is shown.
pub const ETA_MIN_ELAPSED: Duration = Duration::from_secs(5);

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
    /// Solves done and left, when the ETA rests on them rather than on rows.
    solves: Option<(usize, usize)>,
    /// The elapsed time and the work done (rows, or solves) at the first report: the rate
    /// is measured from there.
    first: Option<(Duration, usize)>,
    /// The planned rows of the last report (a log line is written when they grow).
    last_planned: usize,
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
            solves: None,
            first: None,
            last_planned: 0,
        }
    }

    /// The text of one report: points done of planned, failures, elapsed time and ETA.
    pub fn line(&self, done: usize, planned: usize, failed: usize) -> String {
        self.line_after(self.t0.elapsed(), done, planned, failed)
    }

    fn line_after(&self, elapsed: Duration, done: usize, planned: usize, failed: usize) -> String {
        let frac = if planned > 0 {
            (done as f64 / planned as f64).min(1.0)
        } else {
            0.0
        };
        let (work_done, work_planned) = self.work(done, planned);
        let (t1, w1) = self.first.unwrap_or((Duration::ZERO, 0));
        let eta = if done >= planned || work_done < w1 {
            None
        } else {
            eta(
                elapsed.saturating_sub(t1),
                work_done - w1,
                work_planned.saturating_sub(w1),
            )
        };
        let eta = eta.map_or("-".to_string(), human);
        format!(
            "{}: {done}/{planned} ({:.0} %), {failed} failed, {} elapsed, ETA {eta}",
            self.label,
            100.0 * frac,
            human(elapsed.as_secs_f64())
        )
    }

    /// The work done and planned: solves when told them, else rows.
    fn work(&self, done: usize, planned: usize) -> (usize, usize) {
        self.solves
            .map_or((done, planned), |(solved, left)| (solved, solved + left))
    }

    /// Report progress (rate-limited: 10 redraws per second on a terminal; a log line per
    /// tenth of the run or per 30 s otherwise, and when the planned rows grow).
    pub fn update(&mut self, done: usize, planned: usize, failed: usize) {
        let now = Instant::now();
        if self.first.is_none() {
            let (work_done, _) = self.work(done, planned);
            if work_done > 0 {
                self.first = Some((self.t0.elapsed(), work_done));
            }
        }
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
            let grown = planned > self.last_planned && self.last.is_some();
            self.last_planned = planned;
            if decile > self.last_decile || due || grown {
                self.last_decile = decile;
                eprintln!("{}", self.line(done, planned, failed));
            } else {
                return;
            }
        }
        self.last = Some(now);
    }

    /// As [`update`](Self::update), with the ETA from the solves done and known to be left
    /// (`solved`, `left`) instead of the rows: for runs where some rows cost nothing (a
    /// sweep's mirror copies) or where rows are put back from an earlier run.
    pub fn update_solves(
        &mut self,
        done: usize,
        planned: usize,
        failed: usize,
        solved: usize,
        left: usize,
    ) {
        self.solves = Some((solved, left));
        self.update(done, planned, failed);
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
    fn the_eta_counts_solves_when_told_them() {
        let s = Duration::from_secs;
        let mut p = Progress::with_terminal("boundary", false);
        p.first = Some((Duration::ZERO, 0));
        // 300 of 864 rows after 60 s, all solved: 564 rows left at 0.2 s each.
        assert!(p.line_after(s(60), 300, 864, 0).ends_with("ETA 1m52s"));
        // The same rows, but only 150 solved and 200 solves left (the rest are copies):
        // 200 solves at 0.4 s each.
        p.solves = Some((150, 200));
        let l = p.line_after(s(60), 300, 864, 0);
        assert!(l.starts_with("boundary: 300/864 (35 %)"), "{l}");
        assert!(l.ends_with("ETA 1m20s"), "{l}");
        // Solves all done but rows not (copies still to record): no estimate.
        p.solves = Some((500, 0));
        assert!(p.line_after(s(60), 800, 864, 0).ends_with("ETA -"));
        // Rows all done: none either.
        p.solves = Some((500, 10));
        assert!(p.line_after(s(60), 864, 864, 0).ends_with("ETA -"));
    }

    #[test]
    fn the_rate_is_measured_from_the_first_report() {
        let s = Duration::from_secs;
        let mut p = Progress::with_terminal("boundary", false);
        // The first point came after 20 s of set-up; 100 more in the next 20 s: 0.2 s each
        // for the 400 left, not 40 s / 101.
        p.first = Some((s(20), 1));
        assert!(p.line_after(s(40), 101, 501, 0).ends_with("ETA 1m20s"));
        // Under 5 s since the first report: no estimate yet.
        assert!(p.line_after(s(24), 60, 501, 0).ends_with("ETA -"));
    }

    #[test]
    fn eta_waits_for_a_share_of_the_points_and_five_seconds() {
        let s = Duration::from_secs;
        // One point of 864 after 7 s would extrapolate to 1h40m: not shown.
        assert_eq!(eta(s(7), 1, 864), None);
        // Past 5 s but below 5 % of the points: not shown.
        assert_eq!(eta(s(30), 43, 864), None);
        // 5 % done but before 5 s: not shown.
        assert_eq!(eta(s(4), 50, 1000), None);
        // Both met: the mean rate so far times the points left.
        let near = |got: Option<f64>, want: f64| got.is_some_and(|g| (g - want).abs() < 1e-9);
        assert!(near(eta(s(5), 50, 1000), 95.0));
        assert!(near(eta(s(60), 432, 864), 60.0));
        // Nothing planned, nothing done, or everything done: none.
        assert_eq!(eta(s(60), 0, 0), None);
        assert_eq!(eta(s(60), 0, 864), None);
        assert_eq!(eta(s(60), 864, 864), None);
        let p = Progress::with_terminal("boundary", false);
        assert!(p.line(1, 864, 0).ends_with("ETA -"));
    }
}
