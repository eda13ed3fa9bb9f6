//! The one progress display of the long commands (`ieve run`, `bench run`, `reid generate`,
//! `reid evaluate`, `scenes generate`, `episodes generate`), on stderr.
//!
//! - On a terminal: an [`indicatif`] bar with the running figures (success rate, errors, rate)
//!   and an ETA, redrawn in place.
//! - Anywhere else (a file, a pipe, Slurm's `--output`): plain lines, one when a tenth of the
//!   work more is done or [`LINE_EVERY`] has passed since the last, whichever comes first, and
//!   a final line; no carriage returns, so a log reads line by line. The lines come from
//!   [`plain_line`], a pure function of the counts.
//!
//! Log records ([`LogWriter`], the `tracing` subscriber's writer) and [`Progress::println`]
//! lines are printed above the bar instead of through it.

use std::io::{IsTerminal, Write};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};

/// The longest a non-terminal display stays silent while work finishes.
pub const LINE_EVERY: Duration = Duration::from_secs(10);

/// What a display counts.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Spec {
    /// What runs: the prefix of every line (`bench run`, an agent's name, `reid evaluate`).
    pub label: String,
    /// The unit of work, plural (`episodes`, `pairs`, `houses`).
    pub unit: &'static str,
    /// The name of the success rate shown (`Success@1m`), `None` for work without one.
    pub success: Option<&'static str>,
    /// Whether the error count is shown.
    pub errors: bool,
}

impl Spec {
    /// Work with no success rate and no errors to count.
    pub fn plain(label: impl Into<String>, unit: &'static str) -> Spec {
        Spec {
            label: label.into(),
            unit,
            success: None,
            errors: false,
        }
    }

    /// Episodes, with a success rate named `success` and the error count.
    pub fn episodes(label: impl Into<String>, success: &'static str) -> Spec {
        Spec {
            label: label.into(),
            unit: "episodes",
            success: Some(success),
            errors: true,
        }
    }
}

/// Work done so far (this invocation) and to do.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counts {
    pub done: u64,
    pub total: u64,
    pub successes: u64,
    pub errors: u64,
}

/// `5s`, `4m 05s`, `2h 03m`.
pub fn format_duration(d: Duration) -> String {
    let s = d.as_secs();
    match s {
        0..60 => format!("{s}s"),
        60..3600 => format!("{}m {:02}s", s / 60, s % 60),
        _ => format!("{}h {:02}m", s / 3600, s % 3600 / 60),
    }
}

/// `done` units over `elapsed` as a rate: per second from one a second up, else per hour.
pub fn format_rate(done: u64, elapsed: Duration, unit: &str) -> String {
    let per_s = done as f64 / elapsed.as_secs_f64().max(1e-9);
    if per_s >= 1.0 {
        format!("{per_s:.1} {unit}/s")
    } else {
        format!("{:.0} {unit}/h", per_s * 3600.0)
    }
}

/// The running figures: `, Success@1m 0.75, 1 error, 620 episodes/h` (`compact`, for the
/// bar: the rate without its unit, `620/h`).
fn figures(spec: &Spec, c: &Counts, elapsed: Duration, compact: bool) -> String {
    let mut s = String::new();
    if let Some(name) = spec.success {
        let rate = c.successes as f64 / c.done.max(1) as f64;
        s.push_str(&format!(", {name} {rate:.2}"));
    }
    if spec.errors {
        let plural = if c.errors == 1 { "" } else { "s" };
        s.push_str(&format!(", {} error{plural}", c.errors));
    }
    let rate = format_rate(c.done, elapsed, spec.unit);
    let rate = if compact {
        rate.replace(&format!(" {}", spec.unit), "")
    } else {
        rate
    };
    s.push_str(&format!(", {rate}"));
    s
}

/// One plain progress line, e.g. `bench run: 120/800 episodes (15%), Success@1m 0.42, 3 errors,
/// 1420 episodes/h, elapsed 5m 04s, ETA 28m 43s`; with `finished`, the final line
/// `bench run: done, 800/800 episodes, …, in 33m 47s`.
pub fn plain_line(spec: &Spec, c: &Counts, elapsed: Duration, finished: bool) -> String {
    let figures = figures(spec, c, elapsed, false);
    if finished {
        return format!(
            "{}: done, {}/{} {}{figures}, in {}",
            spec.label,
            c.done,
            c.total,
            spec.unit,
            format_duration(elapsed)
        );
    }
    let percent = (c.done * 100).checked_div(c.total).unwrap_or(100);
    let eta = match c.done {
        0 => "?".to_string(),
        done => format_duration(elapsed.mul_f64(c.total.saturating_sub(done) as f64 / done as f64)),
    };
    format!(
        "{}: {}/{} {} ({percent}%){figures}, elapsed {}, ETA {eta}",
        spec.label,
        c.done,
        c.total,
        spec.unit,
        format_duration(elapsed)
    )
}

/// Whether a non-terminal display prints a line now: a tenth of the work more since the last
/// line, or [`LINE_EVERY`] since it (never for the last unit: the final line says it).
pub fn line_due(c: &Counts, last_done: u64, since_last: Duration) -> bool {
    if c.done >= c.total || c.done == last_done {
        return false;
    }
    let step = (c.total / 10).max(1);
    c.done >= last_done + step || since_last >= LINE_EVERY
}

/// The bar being drawn, for [`LogWriter`] (one at a time).
static ACTIVE_BAR: Mutex<Option<ProgressBar>> = Mutex::new(None);

fn active_bar() -> Option<ProgressBar> {
    ACTIVE_BAR.lock().ok().and_then(|b| b.clone())
}

fn set_active_bar(bar: Option<ProgressBar>) {
    if let Ok(mut slot) = ACTIVE_BAR.lock() {
        *slot = bar;
    }
}

enum Display {
    Hidden,
    Bar(ProgressBar),
    Lines,
}

struct State {
    counts: Counts,
    last_line: Instant,
    last_line_done: u64,
    finished: bool,
}

/// A progress display (see the module docs); shared by worker threads.
pub struct Progress {
    spec: Spec,
    display: Display,
    state: Mutex<State>,
    started: Instant,
}

impl Progress {
    /// A display of `total` units: a bar when stderr is a terminal, plain lines otherwise,
    /// nothing unless `show`.
    pub fn new(spec: Spec, total: u64, show: bool) -> Progress {
        Progress::since(Instant::now(), spec, total, show)
    }

    /// [`Progress::new`] for work that began at `started` (a display made on the work's
    /// first report, which brings the total): the rate and the ETA count from there.
    pub fn since(started: Instant, spec: Spec, total: u64, show: bool) -> Progress {
        let display = if !show {
            Display::Hidden
        } else if std::io::stderr().is_terminal() {
            let template = format!(
                "{{prefix}}: [{{bar:20}}] {{pos}}/{{len}} {} (ETA {{eta}}){{wide_msg}}",
                spec.unit
            );
            let style = ProgressStyle::with_template(&template)
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("#>-");
            let bar = ProgressBar::new(total).with_style(style);
            bar.set_prefix(spec.label.clone());
            bar.set_elapsed(started.elapsed());
            bar.enable_steady_tick(Duration::from_secs(1));
            set_active_bar(Some(bar.clone()));
            Display::Bar(bar)
        } else {
            Display::Lines
        };
        Progress {
            spec,
            display,
            state: Mutex::new(State {
                counts: Counts {
                    total,
                    ..Counts::default()
                },
                last_line: Instant::now(),
                last_line_done: 0,
                finished: false,
            }),
            started,
        }
    }

    /// One more unit done.
    pub fn inc(&self, success: bool, error: bool) {
        self.change(|c| {
            c.done += 1;
            c.successes += success as u64;
            c.errors += error as u64;
        });
    }

    /// The counts as the work reports them (`total` is kept); an update older than the last
    /// one seen (fewer done, from a slower thread) is ignored.
    pub fn update(&self, done: u64, successes: u64, errors: u64) {
        self.change(|c| {
            if done >= c.done {
                *c = Counts {
                    done,
                    successes,
                    errors,
                    total: c.total,
                };
            }
        });
    }

    fn change(&self, f: impl FnOnce(&mut Counts)) {
        let Ok(mut s) = self.state.lock() else {
            return;
        };
        f(&mut s.counts);
        let c = s.counts;
        let elapsed = self.started.elapsed();
        match &self.display {
            Display::Hidden => {}
            Display::Bar(bar) => {
                bar.set_position(c.done);
                bar.set_message(figures(&self.spec, &c, elapsed, true));
            }
            Display::Lines => {
                if line_due(&c, s.last_line_done, s.last_line.elapsed()) {
                    eprintln!("{}", plain_line(&self.spec, &c, elapsed, false));
                    s.last_line = Instant::now();
                    s.last_line_done = c.done;
                }
            }
        }
    }

    /// Prints a line on stderr, above the bar.
    pub fn println(&self, line: &str) {
        match &self.display {
            Display::Bar(bar) => bar.println(line),
            Display::Hidden | Display::Lines => eprintln!("{line}"),
        }
    }

    /// Runs `f` (which prints, e.g. to stdout) with the bar cleared, then redraws it.
    pub fn suspend<R>(&self, f: impl FnOnce() -> R) -> R {
        match &self.display {
            Display::Bar(bar) => bar.suspend(f),
            Display::Hidden | Display::Lines => f(),
        }
    }

    /// Ends the display: the bar stays as drawn last, the plain display prints its final
    /// line (nothing when there was nothing to do).
    pub fn finish(&self) {
        let Ok(mut s) = self.state.lock() else {
            return;
        };
        if s.finished {
            return;
        }
        s.finished = true;
        let c = s.counts;
        let elapsed = self.started.elapsed();
        match &self.display {
            Display::Hidden => {}
            Display::Bar(bar) => {
                bar.set_message(figures(&self.spec, &c, elapsed, true));
                bar.finish();
                set_active_bar(None);
            }
            Display::Lines => {
                if c.total > 0 || c.done > 0 {
                    eprintln!("{}", plain_line(&self.spec, &c, elapsed, true));
                }
            }
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        if let Display::Bar(bar) = &self.display {
            // An error cut the work short: leave the bar as it is, on its own line.
            if !bar.is_finished() {
                bar.abandon();
            }
            set_active_bar(None);
        }
    }
}

/// Where log records go: stderr, above the progress bar while one is drawn.
#[derive(Clone, Copy, Debug, Default)]
pub struct LogWriter;

impl Write for LogWriter {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match active_bar() {
            Some(bar) => bar.suspend(|| std::io::stderr().write_all(buf))?,
            None => std::io::stderr().write_all(buf)?,
        }
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        std::io::stderr().flush()
    }
}

impl<'a> tracing_subscriber::fmt::MakeWriter<'a> for LogWriter {
    type Writer = LogWriter;
    fn make_writer(&'a self) -> LogWriter {
        LogWriter
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn counts(done: u64, total: u64, successes: u64, errors: u64) -> Counts {
        Counts {
            done,
            total,
            successes,
            errors,
        }
    }

    #[test]
    fn plain_line_shows_counts_figures_and_eta() {
        let spec = Spec::episodes("bench run", "Success@1m");
        let line = plain_line(
            &spec,
            &counts(120, 800, 48, 3),
            Duration::from_secs(304),
            false,
        );
        assert_eq!(
            line,
            "bench run: 120/800 episodes (15%), Success@1m 0.40, 3 errors, 1421 episodes/h, \
             elapsed 5m 04s, ETA 28m 42s"
        );
        let one_error = plain_line(&spec, &counts(1, 2, 0, 1), Duration::from_secs(2), false);
        assert!(one_error.contains(", 1 error,"), "{one_error}");
    }

    #[test]
    fn plain_line_final_and_without_figures() {
        let spec = Spec::plain("reid evaluate", "pairs");
        let line = plain_line(
            &spec,
            &counts(300, 300, 0, 0),
            Duration::from_secs(60),
            true,
        );
        assert_eq!(
            line,
            "reid evaluate: done, 300/300 pairs, 5.0 pairs/s, in 1m 00s"
        );
        let start = plain_line(&spec, &counts(0, 0, 0, 0), Duration::ZERO, false);
        assert_eq!(
            start,
            "reid evaluate: 0/0 pairs (100%), 0 pairs/h, elapsed 0s, ETA ?"
        );
        assert!(!line.contains('\r') && !start.contains('\r'));
    }

    #[test]
    fn durations_and_rates_read_at_a_glance() {
        assert_eq!(format_duration(Duration::from_secs(5)), "5s");
        assert_eq!(format_duration(Duration::from_secs(245)), "4m 05s");
        assert_eq!(format_duration(Duration::from_secs(7380)), "2h 03m");
        assert_eq!(
            format_rate(10, Duration::from_secs(60), "episodes"),
            "600 episodes/h"
        );
        assert_eq!(
            format_rate(30, Duration::from_secs(10), "pairs"),
            "3.0 pairs/s"
        );
    }

    #[test]
    fn lines_come_every_tenth_or_every_interval_but_not_for_the_last_unit() {
        let short = Duration::from_secs(1);
        assert!(!line_due(&counts(9, 100, 0, 0), 0, short));
        assert!(line_due(&counts(10, 100, 0, 0), 0, short));
        assert!(!line_due(&counts(15, 100, 0, 0), 10, short));
        assert!(line_due(&counts(15, 100, 0, 0), 10, LINE_EVERY));
        assert!(
            !line_due(&counts(10, 10, 0, 0), 0, LINE_EVERY),
            "the final line says it"
        );
        assert!(
            !line_due(&counts(5, 10, 0, 0), 5, LINE_EVERY),
            "nothing new"
        );
        assert!(
            line_due(&counts(1, 3, 0, 0), 0, short),
            "small work: every unit"
        );
    }

    #[test]
    fn hidden_display_counts_and_prints_nothing() {
        let p = Progress::new(Spec::episodes("x", "success"), 4, false);
        p.inc(true, false);
        p.update(3, 2, 1);
        p.update(2, 0, 0);
        let c = p.state.lock().map(|s| s.counts).unwrap_or_default();
        assert_eq!(c, counts(3, 4, 2, 1), "a stale update is ignored");
        p.finish();
    }
}
