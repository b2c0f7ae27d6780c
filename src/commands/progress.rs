//! The terminal display of `dthsim run` on stderr: the setup stages with their sizes, then the
//! time loop's progress.
//!
//! On a terminal the loop shows a bar with the simulated time, the loop's rate in simulated
//! milliseconds per wall-clock second and an ETA. When stderr is not a terminal (a log file, a
//! batch job, a pipe) it prints plain lines instead: one each time the simulated time crosses a
//! tenth of the run, and one at least every [`LINE_EVERY_S`] of wall time in between.
//!
//! The rate is the loop's own: measured from a reference point taken once the loop has settled
//! ([`SETTLE_WALL_S`] of wall time or [`SETTLE_FRACTION`] of the simulated time after its first
//! step, whichever comes first), so the setup, the first page faults and the warm-up of the
//! caches do not enter it. Until it is known the ETA reads "measuring". With a rate `r`
//! (simulated seconds per wall second) the ETA is `(T - t) / r`.
//!
//! Drawing is throttled to [`DRAW_EVERY_S`]: the per-sample cost is one clock read.

use std::io::IsTerminal;
use std::time::Instant;

/// Wall time after the loop's first step before the rate is measured, s.
pub const SETTLE_WALL_S: f64 = 1.0;
/// Fraction of the simulated time after which the rate is measured (if sooner).
pub const SETTLE_FRACTION: f64 = 0.02;
/// Longest wall time between two plain progress lines, s.
pub const LINE_EVERY_S: f64 = 10.0;
/// Shortest wall time between two redraws of the bar, s.
pub const DRAW_EVERY_S: f64 = 0.2;

/// Where the progress goes.
enum Mode {
    Bar(indicatif::ProgressBar),
    Lines,
    Off,
}

/// The progress display of one run.
pub struct Progress {
    mode: Mode,
    total_s: f64,
    t_setup: Instant,
    /// First step of the loop.
    loop_start: Option<Instant>,
    /// The reference point of the rate: (wall, simulated time).
    reference: Option<(Instant, f64)>,
    last_draw: Option<Instant>,
    /// Next tenth (1..=10) that prints a plain line.
    next_tenth: u32,
    last_line: Option<Instant>,
    /// Simulated time of the last plain line.
    last_t_s: f64,
}

/// `1m 05s`, `12 s`, `2.5 s`, `2h 03m`.
pub fn human_duration(s: f64) -> String {
    if !s.is_finite() {
        return "?".into();
    }
    if s < 9.95 {
        return format!("{:.1} s", s.max(0.0));
    }
    let s = s.round() as u64;
    if s >= 3600 {
        format!("{}h {:02}m", s / 3600, (s % 3600) / 60)
    } else if s >= 60 {
        format!("{}m {:02}s", s / 60, s % 60)
    } else {
        format!("{s} s")
    }
}

impl Progress {
    /// A display for a run of `total_s` simulated seconds; `enabled` false shows nothing. A
    /// bar when stderr is a terminal, plain lines otherwise.
    pub fn new(total_s: f64, enabled: bool) -> Self {
        let mode = if !enabled {
            Mode::Off
        } else if std::io::stderr().is_terminal() {
            let b = indicatif::ProgressBar::new(1000);
            b.set_style(
                indicatif::ProgressStyle::with_template("{spinner} [{bar:40}] {msg}")
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
                    .progress_chars("=> "),
            );
            Mode::Bar(b)
        } else {
            Mode::Lines
        };
        Self {
            mode,
            total_s,
            t_setup: Instant::now(),
            loop_start: None,
            reference: None,
            last_draw: None,
            next_tenth: 1,
            last_line: None,
            last_t_s: f64::NEG_INFINITY,
        }
    }

    /// Whether anything is shown.
    pub fn enabled(&self) -> bool {
        !matches!(self.mode, Mode::Off)
    }

    /// Prints a setup stage (`setup: ...`) with the wall time since the display was created.
    pub fn stage(&self, what: &str) {
        if self.enabled() {
            let msg = format!(
                "setup [{:.1} s]: {what}",
                self.t_setup.elapsed().as_secs_f64()
            );
            // before the loop's first step the bar has not been drawn: a plain line
            match &self.mode {
                Mode::Bar(b) if self.loop_start.is_some() => b.println(msg),
                _ => eprintln!("{msg}"),
            }
        }
    }

    /// The loop's rate, simulated seconds per wall second, once measured.
    fn rate(&self, now: Instant, t_s: f64) -> Option<f64> {
        let (w0, t0) = self.reference?;
        let dw = now.duration_since(w0).as_secs_f64();
        (dw >= 0.5 * DRAW_EVERY_S && t_s > t0).then(|| (t_s - t0) / dw)
    }

    fn status(&self, now: Instant, t_s: f64) -> String {
        let loop_s = self
            .loop_start
            .map_or(0.0, |w| now.duration_since(w).as_secs_f64());
        let rate = match self.rate(now, t_s) {
            Some(r) => format!(
                "{:.3} ms simulated per wall s, ETA {}",
                1e3 * r,
                human_duration((self.total_s - t_s).max(0.0) / r)
            ),
            None => "rate and ETA: measuring".into(),
        };
        format!(
            "{:.0} % ({:.4} / {:.4} s simulated), loop {}, {rate}",
            100.0 * t_s / self.total_s,
            t_s,
            self.total_s,
            human_duration(loop_s),
        )
    }

    /// The loop has reached simulated time `t_s` (called at every sample).
    pub fn update(&mut self, t_s: f64) {
        if !self.enabled() {
            return;
        }
        let now = Instant::now();
        let start = match self.loop_start {
            Some(w) => w,
            None => {
                self.stage("done; the time loop runs");
                self.loop_start = Some(now);
                now
            }
        };
        if self.reference.is_none()
            && (now.duration_since(start).as_secs_f64() >= SETTLE_WALL_S
                || t_s >= SETTLE_FRACTION * self.total_s)
        {
            self.reference = Some((now, t_s));
        }
        match &self.mode {
            Mode::Bar(b) => {
                if self
                    .last_draw
                    .is_none_or(|l| now.duration_since(l).as_secs_f64() >= DRAW_EVERY_S)
                {
                    self.last_draw = Some(now);
                    b.set_position((1000.0 * t_s / self.total_s).clamp(0.0, 1000.0) as u64);
                    b.set_message(self.status(now, t_s));
                }
            }
            Mode::Lines => {
                let tenth_reached = self.next_tenth <= 10
                    && t_s >= f64::from(self.next_tenth) * 0.1 * self.total_s * (1.0 - 1e-12);
                let quiet_too_long =
                    self.last_line.unwrap_or(start).elapsed().as_secs_f64() >= LINE_EVERY_S;
                if tenth_reached || quiet_too_long {
                    while self.next_tenth <= 10
                        && t_s >= f64::from(self.next_tenth) * 0.1 * self.total_s * (1.0 - 1e-12)
                    {
                        self.next_tenth += 1;
                    }
                    self.last_line = Some(now);
                    self.last_t_s = t_s;
                    eprintln!("progress: {}", self.status(now, t_s));
                }
            }
            Mode::Off => {}
        }
    }

    /// Clears the bar (the summary follows); in plain mode prints the last line at the end
    /// time `t_end_s` of the loop if the last line was earlier.
    pub fn finish(&mut self, t_end_s: f64) {
        match &self.mode {
            Mode::Bar(b) => b.finish_and_clear(),
            Mode::Lines if self.loop_start.is_some() && self.last_t_s < t_end_s => {
                eprintln!("progress: {}", self.status(Instant::now(), t_end_s));
            }
            _ => {}
        }
    }
}
