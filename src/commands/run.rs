//! `dthsim run`: integrate a scenario in time and stream the result to an MCAP file.

use std::path::PathBuf;
use std::time::Instant;

use crate::discretisation::Plan;
use crate::output::csv::{CsvFiles, CsvRecorder, CSV_TABLES};
use crate::output::safe::{Claimed, PendingFile};
use crate::output::{
    EnergySample, FieldSample, Layout, LogLevel, McapSink, ProbeSample, RigidSample, RunInfo,
    RunStatus,
};
use crate::scenario::Scenario;
use crate::solver::{
    validate, FieldFrame, Observer, ObserverError, ObserverResult, RunStats, Sample, SolverError,
    StopFlag, StopReason,
};

use super::progress::Progress;
use super::CommandError;
use crate::case::{Case, CaseForcing, Execution, RunSettings};

pub use crate::case::{DEFAULT_DURATION_S, DEFAULT_FIELD_RATE_HZ, DEFAULT_SAMPLE_RATE_HZ};
/// Energy a blow may create, relative to the piston's, before the run warns that it is not
/// energy-consistent: the bit keeps a little kinetic and contact energy at the end of a
/// blow, so the ledger of a resolved contact is not exactly zero, but never positive by more
/// than this (issue 15, item 3).
pub const CONTACT_LEDGER_TOLERANCE: f64 = 0.05;
/// Field snapshots carry at most this many points along the string (evenly strided nodes).
pub const MAX_FIELD_POINTS: usize = 501;

/// Options of `dthsim run` from the command line.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Output path (`-o`).
    pub output: Option<PathBuf>,
    /// Duration override, s.
    pub duration_s: Option<f64>,
    /// Time step override, s.
    pub dt_s: Option<f64>,
    /// Show the setup stages and the progress on stderr (a bar on a terminal, plain lines
    /// otherwise: [`super::progress`]).
    pub progress: bool,
    /// Also write the CSV tables into this folder (`--csv`; overrides `[output] csv`).
    pub csv_dir: Option<PathBuf>,
    /// Also write the per-channel counts as JSON here (checked before the run).
    pub counts_json: Option<PathBuf>,
    /// Stream the run live to Foxglove (`--live`).
    pub live: Option<LiveOptions>,
    /// Write outputs through symbolic links (`--follow-symlinks`).
    pub follow_symlinks: bool,
    /// Run even above the soft limits of the estimate (`--yes`).
    pub yes: bool,
    /// Run a contact model whose stiffest contact the step does not resolve
    /// (`--allow-unresolved`); the summary then reports the energy the blows created.
    pub allow_unresolved: bool,
    /// Track every probe's per-blow extrema exact to the integration step (the `/extrema`
    /// channel; on unless `--no-exact-extrema`, its cost is in BENCHMARKS.md).
    pub exact_extrema: bool,
    /// Take the stress envelope (`/envelope`) over every integration step at every node
    /// (`--exact-envelope`) instead of over the field snapshots at the field nodes.
    pub exact_envelope: bool,
}

/// A stop requested during setup (before the loop, which checks the flag itself) ends the
/// command before the next stage, with no file.
fn stopped(stop: Option<&StopFlag>) -> Result<(), CommandError> {
    match stop {
        Some(f) if f.load(std::sync::atomic::Ordering::Relaxed) => Err(CommandError::Interrupted),
        _ => Ok(()),
    }
}

/// `dthsim run --live HOST:PORT [--live-wait S]`.
#[derive(Debug, Clone, PartialEq)]
pub struct LiveOptions {
    /// Host to bind (`127.0.0.1`: this machine only).
    pub host: String,
    /// Port (0: any free port; Foxglove's default is 8765).
    pub port: u16,
    /// How long to wait for a viewer to subscribe before the run starts, s (0: do not wait).
    pub wait_s: f64,
    /// Binding an address other than loopback was asked for explicitly (`--live-public`).
    pub public: bool,
}

impl LiveOptions {
    /// Parses `HOST:PORT` (bad input names `--live`).
    pub fn parse(address: &str, wait_s: f64) -> Result<Self, CommandError> {
        let bad = |allowed: &str| usage("--live", address, allowed);
        let (host, port) = address
            .rsplit_once(':')
            .ok_or_else(|| bad("must be HOST:PORT, e.g. 127.0.0.1:8765"))?;
        if host.is_empty() {
            return Err(bad("must be HOST:PORT with a host, e.g. 127.0.0.1:8765"));
        }
        let port: u16 = port
            .parse()
            .map_err(|_| bad("the port must be an integer in 0..=65535 (0: any free port)"))?;
        if !(wait_s.is_finite() && (0.0..=86_400.0).contains(&wait_s)) {
            return Err(usage(
                "--live-wait",
                wait_s,
                "must be a number of seconds in 0..=86400",
            ));
        }
        Ok(Self {
            host: host.to_string(),
            port,
            wait_s,
            public: false,
        })
    }

    /// Refuses an address other than loopback unless `public` (`--live-public`); with it, the
    /// returned text is the warning to print.
    pub fn exposure(&self) -> Result<Option<String>, CommandError> {
        let host = self.host.trim_start_matches('[').trim_end_matches(']');
        let loopback = host.eq_ignore_ascii_case("localhost")
            || host
                .parse::<std::net::IpAddr>()
                .is_ok_and(|ip| ip.is_loopback());
        if loopback {
            return Ok(None);
        }
        if !self.public {
            return Err(usage(
                "--live",
                format!("{}:{}", self.host, self.port),
                "binds an address other than this machine's loopback (127.0.0.1, ::1, localhost); anyone who can reach it sees the run: add --live-public to allow it",
            ));
        }
        Ok(Some(format!(
            "live: listening on {}:{}, reachable from other machines (--live-public); the stream is not authenticated",
            self.host, self.port
        )))
    }
}

/// What a finished (or interrupted) run reports.
#[derive(Debug, Clone)]
pub struct RunReport {
    /// Output file.
    pub path: PathBuf,
    /// Solver statistics.
    pub stats: RunStats,
    /// Messages per channel.
    pub counts: crate::output::ChannelCounts,
    /// Wall time in seconds, total.
    pub wall_s: f64,
    /// Plan used.
    pub plan: Plan,
    /// Peak resident memory (VmHWM) in KiB, if known.
    pub peak_rss_kib: Option<u64>,
    /// For contact runs: the model's counters and its last blow, as printed.
    pub contact_summary: Option<String>,
    /// Where sections declare `yield_strength_pa`: the margin of each, as printed.
    pub yield_summary: Option<String>,
    /// The stress envelope (`/envelope`): what it was taken over and its peaks, as printed.
    pub envelope_summary: Option<String>,
}

fn usage(flag: &str, value: impl std::fmt::Display, allowed: &str) -> CommandError {
    CommandError::Usage {
        flag: flag.into(),
        value: value.to_string(),
        allowed: allowed.into(),
    }
}

/// Peak resident set size of this process in KiB (Linux `/proc/self/status`, `VmHWM`).
pub fn peak_rss_kib() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    s.lines()
        .find(|l| l.starts_with("VmHWM:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()
}

/// The node stride of field snapshots.
fn field_stride(nodes: usize) -> usize {
    nodes.div_ceil(MAX_FIELD_POINTS - 1).max(1)
}

/// The per-blow log line (`tools/blow_table.py` parses it).
fn blow_message(b: &crate::contact::BlowSummary) -> String {
    format!(
        "blow {} figures: piston {:.2} J, into rock {:.2} J, into string {:.2} J, rebound {:.2} J, penetration {:.4e} m, depth {:.4e} m, peak bit-string force {:.4e} N, string impulse {:.4e} N s",
        b.index,
        b.piston_energy_j,
        b.rock_energy_j,
        b.string_energy_j,
        b.rebound_energy_j,
        b.penetration_m,
        b.depth_m,
        b.peak_string_force_n,
        b.string_impulse_n_s
    )
}

/// The observer of a run: the MCAP file, the optional CSV tables and the progress display.
struct McapObserver<'a> {
    sink: &'a mut McapSink,
    /// Impact period for the per-blow log events, and the next blow's index.
    period_s: Option<f64>,
    next_blow: u64,
    progress: &'a mut Progress,
    /// What the setup display says when the driver has chosen the formulation.
    setup_modal: String,
    setup_physical: String,
    /// The CSV tables (`--csv`, `[output] csv`).
    csv: Option<&'a mut CsvRecorder>,
    /// The total energy ledger at the last sample, and its largest relative residual.
    total: Option<(crate::contact::TotalLedger, f64)>,
    /// Probe names (per-blow extrema log) and the run's envelope (summary).
    probe_names: Vec<String>,
    envelope: Option<crate::solver::EnvelopeRecord>,
    /// Track the per-blow extrema exact to the step (`--exact-extrema`).
    exact_extrema: bool,
    /// The envelope over every step (`--exact-envelope`).
    exact_envelope: bool,
}

/// The per-blow extrema log line (exact to the integration step).
fn extrema_message(e: &crate::solver::ExtremaRecord, names: &[String]) -> String {
    let mut msg = format!(
        "blow {} extrema over every step ({:.6} .. {:.6} s):",
        e.period + 1,
        e.period_start_s,
        e.t_s
    );
    for p in 0..e.max_stress_pa.len() {
        let name = names.get(p).map_or("?", |n| n.as_str());
        msg.push_str(&format!(
            " {name} max {:.4} MPa at {:.6} s, min {:.4} MPa at {:.6} s, p2p {:.4} MPa;",
            e.max_stress_pa[p] * 1e-6,
            e.t_max_s[p],
            e.min_stress_pa[p] * 1e-6,
            e.t_min_s[p],
            (e.max_stress_pa[p] - e.min_stress_pa[p]) * 1e-6
        ));
    }
    msg
}

impl McapObserver<'_> {
    /// The sink's result as the observer's: its `OutputError` travels typed inside
    /// [`ObserverError`] to `run`, which returns it as [`CommandError::Output`].
    fn keep<T>(&mut self, r: Result<T, crate::output::OutputError>) -> ObserverResult {
        r.map(|_| ()).map_err(ObserverError::new)
    }

    /// The `blow N at t` log lines of the blows that started by `t_s` (once each).
    fn blow_starts(&mut self, t_s: f64) -> ObserverResult {
        if let Some(t_period) = self.period_s {
            while self.next_blow as f64 * t_period <= t_s {
                let msg = format!(
                    "blow {} at t = {:.6} s",
                    self.next_blow + 1,
                    self.next_blow as f64 * t_period
                );
                let r = self.sink.log(t_s, LogLevel::Info, &msg);
                self.keep(r)?;
                self.next_blow += 1;
            }
        }
        Ok(())
    }

    /// The contact model's events, per-blow figures and `/contact` message.
    fn contact_sample(
        &mut self,
        m: &crate::contact::ContactRecord<'_>,
        s: &Sample,
    ) -> ObserverResult {
        let t_s = s.t_s;
        for w in m.warnings {
            eprintln!("warning: {w}");
            let r = self.sink.log(t_s, LogLevel::Warning, w);
            self.keep(r)?;
        }
        let total = m.ledger.total(&crate::contact::StringEnergy {
            kinetic_j: s.kinetic_relative_j + s.kinetic_rigid_j,
            strain_j: s.strain_j,
            dissipated_j: s.dissipated_j,
            work_j: s.work_j,
        });
        let worst = self
            .total
            .map_or(0.0, |t| t.1)
            .max(total.relative_residual());
        self.total = Some((total, worst));
        for e in m.events {
            let msg = format!(
                "{} contact {} at t = {:.7} s",
                e.interface.name(),
                if e.closed { "closed" } else { "opened" },
                e.t_s
            );
            let r = self.sink.log(t_s, LogLevel::Info, &msg);
            self.keep(r)?;
        }
        for b in m.blows {
            let msg = blow_message(b);
            let r = self.sink.log(t_s, LogLevel::Info, &msg);
            self.keep(r)?;
            if let Some(c) = self.csv.as_deref_mut() {
                let r = c.contact_blow(b);
                self.keep(r)?;
            }
        }
        let c = m.state;
        let r = self.sink.write_contact(
            t_s,
            &crate::output::ContactSample {
                piston_bit_force_n: c.piston_bit_force_n,
                rock_force_n: c.rock_force_n,
                force_on_string_n: c.force_on_string_n,
                piston_displacement_m: c.piston_u_m,
                piston_velocity_m_s: c.piston_v_m_s,
                bit_displacement_m: c.bit_u_m,
                bit_velocity_m_s: c.bit_v_m_s,
                penetration_m: c.penetration_m,
                depth_drilled_m: c.depth_drilled_m,
                blow: c.blow as f64,
                energy_in_j: total.work_in_j,
                energy_stored_j: total.stored_j,
                energy_removed_j: total.removed_j,
                energy_dissipated_j: total.dissipated_j,
                energy_residual_j: total.residual_j,
            },
        );
        self.keep(r)
    }
}

impl Observer for McapObserver<'_> {
    fn extrema_period_s(&self) -> Option<f64> {
        // A run without a blow period: one record over the whole run.
        self.exact_extrema
            .then(|| self.period_s.unwrap_or(f64::MAX))
    }

    fn extrema(&mut self, e: &crate::solver::ExtremaRecord) -> ObserverResult {
        let r = self.sink.write_extrema(&crate::output::ExtremaSample {
            t_s: e.t_s,
            period_start_s: e.period_start_s,
            period: e.period,
            max_stress_pa: &e.max_stress_pa,
            min_stress_pa: &e.min_stress_pa,
            t_max_s: &e.t_max_s,
            t_min_s: &e.t_min_s,
        });
        self.keep(r)?;
        let msg = extrema_message(e, &self.probe_names);
        let r = self.sink.log(e.t_s, LogLevel::Info, &msg);
        self.keep(r)
    }

    fn wants_envelope(&self) -> bool {
        true
    }

    fn envelope_every_step(&self) -> bool {
        self.exact_envelope
    }

    fn envelope(&mut self, e: &crate::solver::EnvelopeRecord) -> ObserverResult {
        let r = self.sink.write_envelope(&crate::output::EnvelopeSample {
            t_s: e.t_s,
            depth_m: &e.depth_m,
            max_tension_pa: &e.max_tension_pa,
            t_max_tension_s: &e.t_max_tension_s,
            max_compression_pa: &e.max_compression_pa,
            t_max_compression_s: &e.t_max_compression_s,
            snapshots: e.snapshots,
            every_step: e.every_step,
            steps: e.steps,
        });
        self.envelope = Some(e.clone());
        self.keep(r)
    }

    /// Contact runs: the driver hands the model's figures over just before the sample (the
    /// blow-start lines first, as in a run without contact).
    fn contact(&mut self, s: &Sample, c: &crate::contact::ContactRecord<'_>) -> ObserverResult {
        self.blow_starts(s.t_s)?;
        self.contact_sample(c, s)
    }

    fn sample(&mut self, s: &Sample) -> ObserverResult {
        self.blow_starts(s.t_s)?;
        let sink = &mut *self.sink;
        let r = sink
            .write_probes(
                s.t_s,
                &ProbeSample {
                    u_rel_m: &s.probe_u_m,
                    v_rel_m_s: &s.probe_v_m_s,
                    stress_pa: &s.probe_stress_pa,
                },
            )
            .and_then(|_| sink.write_force(s.t_s, s.force_n))
            .and_then(|_| {
                sink.write_energy(
                    s.t_s,
                    &EnergySample {
                        kinetic_relative_j: s.kinetic_relative_j,
                        kinetic_rigid_j: s.kinetic_rigid_j,
                        strain_j: s.strain_j,
                        dissipated_j: s.dissipated_j,
                        external_work_j: s.work_j,
                        residual_j: s.residual_j,
                    },
                )
            })
            .and_then(|_| {
                sink.write_rigid(
                    s.t_s,
                    &RigidSample {
                        displacement_m: s.rigid[0],
                        velocity_m_s: s.rigid[1],
                        acceleration_m_s2: s.rigid[2],
                    },
                )
            });
        self.keep(r)?;
        if let Some(c) = self.csv.as_deref_mut() {
            let r = c.sample(s);
            self.keep(r)?;
        }
        Ok(())
    }

    fn field(&mut self, f: &FieldFrame) -> ObserverResult {
        let r = self.sink.write_field(
            f.t_s,
            &FieldSample {
                u_rel_m: &f.u_rel_m,
                v_rel_m_s: &f.v_rel_m_s,
                stress_pa: &f.stress_pa,
            },
        );
        self.keep(r)
    }

    fn progress(&mut self, t_s: f64) {
        self.progress.update(t_s);
    }

    fn formulation(&mut self, modal: bool) {
        self.progress.stage(if modal {
            &self.setup_modal
        } else {
            &self.setup_physical
        });
    }
}

/// The run's scenario with the command-line overrides, and its duration, validated.
fn resolve(s: &Scenario, opts: &RunOptions) -> Result<(Scenario, f64), CommandError> {
    if let Some(dt) = opts.dt_s {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(usage(
                "--dt",
                dt,
                "must be a finite time step > 0 in seconds",
            ));
        }
    }
    let mut s = s.clone();
    if let Some(dt) = opts.dt_s {
        s.integration.dt_s = Some(dt);
    }
    let duration = opts
        .duration_s
        .or(s.integration.duration_s)
        .unwrap_or(DEFAULT_DURATION_S);
    if !(duration.is_finite() && duration > 0.0) {
        return Err(usage(
            "--duration",
            duration,
            "must be a finite duration > 0 in seconds",
        ));
    }
    Ok((s, duration))
}

/// The CSV tables of the run (`--csv DIR`, else `[output] csv`), checked against the inputs and
/// the other outputs and reserved; the folder is created if missing.
fn prepare_csv(
    s: &Scenario,
    opts: &RunOptions,
    mcap: &PendingFile,
    counts: Option<&PendingFile>,
) -> Result<Option<CsvFiles>, CommandError> {
    let (dir, flag) = match (&opts.csv_dir, &s.output.csv) {
        (Some(d), _) => (d.clone(), "--csv"),
        (None, Some(d)) => (d.clone(), "output.csv"),
        (None, None) => return Ok(None),
    };
    let bad = |why: String| usage(flag, dir.display(), &why);
    if dir.as_os_str().is_empty() {
        return Err(bad("must be a folder name, e.g. out/csv".into()));
    }
    if dir.exists() && !dir.is_dir() {
        return Err(bad(
            "is not a folder; give a folder for the CSV tables".into()
        ));
    }
    std::fs::create_dir_all(&dir).map_err(|e| bad(format!("cannot create the folder ({e})")))?;
    let mut claimed = super::outputs::scenario_inputs(s);
    claimed.push(Claimed::new("the MCAP output", mcap.path()));
    if let Some(c) = counts {
        claimed.push(Claimed::new("the --counts-json output", c.path()));
    }
    let follow = opts.follow_symlinks;
    let mut claim =
        |name: &str| super::outputs::claim_output(flag, &dir.join(name), &mut claimed, follow);
    let [p, f, e, b] = CSV_TABLES;
    Ok(Some(CsvFiles {
        probes: claim(p)?,
        force: claim(f)?,
        energy: claim(e)?,
        blows: claim(b)?,
    }))
}

/// The run's metadata record and the layout of its values.
fn run_info(
    s: &Scenario,
    case: &Case,
    spec: &crate::solver::RunSpec,
    duration: f64,
) -> (RunInfo, Layout) {
    let model = &case.model;
    let plan = &case.plan;
    let nodes = model.mesh().nodes_m();
    let stride = spec.field_stride;
    let field_depths: Vec<f64> = crate::solver::field_nodes(nodes.len(), stride)
        .into_iter()
        .map(|i| nodes[i])
        .collect();
    let info = RunInfo {
        scenario_name: s.name.clone(),
        scenario_path: s.file.display().to_string(),
        scenario_toml: s.text.clone(),
        dthsim_version: env!("CARGO_PKG_VERSION").to_string(),
        discretisation: vec![
            ("elements".into(), model.mesh().element_count().to_string()),
            (
                "element_size_m".into(),
                format!("{:e}", model.mesh().max_element_length_m()),
            ),
            ("mass_matrix".into(), plan.mass.name().into()),
            ("method".into(), plan.method_name.clone()),
            ("dt_s".into(), format!("{:e}", plan.dt_s)),
            ("duration_s".into(), format!("{duration}")),
            (
                "max_frequency_hz".into(),
                format!("{}", plan.max_frequency_hz),
            ),
            (
                "estimated_frequency_error".into(),
                format!("{:e}", plan.estimated_error),
            ),
            (
                "frequency_error_target".into(),
                format!("{:e}", plan.target),
            ),
            ("sample_every_steps".into(), spec.sample_every.to_string()),
            ("field_every_steps".into(), spec.field_every.to_string()),
            ("field_node_stride".into(), stride.to_string()),
        ],
    };
    let layout = Layout {
        string_length_m: s.string.length_m(),
        node_depth_m: field_depths,
        probe_depth_m: case.probes.iter().map(|p| p.depth_m).collect(),
        probe_names: case.probes.iter().map(|p| p.name.clone()).collect(),
    };
    (info, layout)
}

/// The live server (`--live`): an address that cannot be bound is bad input, before any file.
#[cfg(feature = "live")]
fn start_live(opts: &RunOptions) -> Result<Option<crate::output::LiveServer>, CommandError> {
    match &opts.live {
        Some(l) => Ok(Some(
            crate::output::LiveServer::start(&l.host, l.port)
                .map_err(|e| usage("--live", format!("{}:{}", l.host, l.port), &e.to_string()))?,
        )),
        None => Ok(None),
    }
}

/// Without the `live` feature `--live` is refused.
#[cfg(not(feature = "live"))]
fn start_live(opts: &RunOptions) -> Result<Option<()>, CommandError> {
    if opts.live.is_some() {
        return Err(usage(
            "--live",
            "(given)",
            "this dthsim was built without the `live` feature",
        ));
    }
    Ok(None)
}

/// Attaches the live server to the sink, first waiting (`--live-wait`) for a viewer.
#[cfg(feature = "live")]
fn attach_live(
    sink: &mut McapSink,
    live: Option<crate::output::LiveServer>,
    opts: &RunOptions,
    stop: Option<&StopFlag>,
) {
    let (Some(server), Some(l)) = (live, &opts.live) else {
        return;
    };
    eprintln!(
        "live: ws://{}:{} (Foxglove: Open connection, Foxglove WebSocket)",
        l.host,
        server.port()
    );
    if l.wait_s > 0.0 {
        eprintln!(
            "live: waiting up to {} s for a viewer to subscribe",
            l.wait_s
        );
        // in slices, so that a signal ends the wait too
        let t_wait = Instant::now();
        let mut seen = false;
        while !seen && t_wait.elapsed().as_secs_f64() < l.wait_s && stopped(stop).is_ok() {
            let left = (l.wait_s - t_wait.elapsed().as_secs_f64()).clamp(0.0, 0.1);
            seen = server.wait_for_subscriber(std::time::Duration::from_secs_f64(left));
        }
        eprintln!(
            "live: {}",
            if seen {
                "viewer subscribed, starting"
            } else {
                "no viewer yet, starting anyway"
            }
        );
    }
    sink.attach_live(server);
}

#[cfg(not(feature = "live"))]
fn attach_live(_: &mut McapSink, _: Option<()>, _: &RunOptions, _: Option<&StopFlag>) {}

/// The contact model of a contact run (its warning about an unresolved contact in `/log`).
fn contact_model(
    case: &Case,
    sink: &mut McapSink,
) -> Result<Option<crate::contact::ContactModel>, CommandError> {
    let CaseForcing::Contact(c) = &case.forcing else {
        return Ok(None);
    };
    let dt = case.plan.dt_s;
    let end = crate::contact::StringEnd::of_model(&case.model);
    let mut m = match end {
        Some(e) => crate::contact::ContactModel::for_string(c, dt, e),
        None => crate::contact::ContactModel::new(c, dt),
    }
    .and_then(|m| m.with_blow_timing(case.scenario.blow_timing))
    .map_err(|e| usage("scenario [contact]", e.to_string(), "a valid contact model"))?;
    // stderr: the rod contacts (the rigid-body criterion was printed with the estimate)
    for w in crate::contact::resolution_warnings(c, dt, end, false) {
        eprintln!("warning: {w}");
    }
    for w in crate::contact::resolution_warnings(c, dt, end, true) {
        sink.log(0.0, LogLevel::Warning, &w)
            .map_err(CommandError::Output)?;
    }
    m.set_record_events(true);
    m.set_keep_blows(false);
    Ok(Some(m))
}

/// The run's status, statistics and failure from the simulation's stop reason (a failure is
/// logged); the statistics are the simulation's own, also after a failure.
fn outcome(
    run: Execution,
    sink: &mut McapSink,
) -> (RunStatus, RunStats, Option<crate::solver::SolverError>) {
    let Execution { reason, stats } = run;
    match reason {
        Ok(StopReason::Finished) => (RunStatus::Complete, stats, None),
        Ok(StopReason::Interrupted) => (
            RunStatus::Interrupted {
                at_time_s: stats.t_end_s,
            },
            stats,
            None,
        ),
        Ok(StopReason::GuardFailed(e)) | Err(e) => {
            let at = e.when().map_or(stats.t_end_s, |(t, _)| t);
            let _ = sink.log(at, LogLevel::Error, &e.to_string());
            (
                RunStatus::Failed {
                    at_time_s: at,
                    reason: e.to_string(),
                },
                stats,
                Some(e),
            )
        }
    }
}

/// The `run_statistics` record.
fn stat_pairs(stats: &RunStats, wall_s: f64, peak: Option<u64>) -> Vec<(String, String)> {
    vec![
        ("steps".to_string(), stats.steps.to_string()),
        ("dofs".to_string(), stats.dofs.to_string()),
        ("formulation".to_string(), stats.formulation.clone()),
        ("setup_wall_s".to_string(), format!("{:.3}", stats.setup_s)),
        ("loop_wall_s".to_string(), format!("{:.3}", stats.loop_s)),
        (
            "ns_per_dof_step".to_string(),
            format!("{:.3}", stats.ns_per_dof_step),
        ),
        ("total_wall_s".to_string(), format!("{wall_s:.3}")),
        (
            "peak_probe_stress_pa".to_string(),
            format!("{:e}", stats.peak_probe_stress_pa),
        ),
        (
            "peak_field_stress_pa".to_string(),
            format!("{:e}", stats.peak_field_stress_pa),
        ),
        (
            "max_relative_energy_residual".to_string(),
            format!("{:e}", stats.max_relative_residual),
        ),
        (
            "peak_rss_kib".to_string(),
            peak.map(|p| p.to_string()).unwrap_or_default(),
        ),
    ]
}

/// The end of a contact run: the last blow (logged, and in the CSV table), the counters, the
/// energy ledger (a warning if the blow created energy); returns the summary text and adds the
/// counters to `stat_pairs`.
fn finish_contact(
    m: &mut crate::contact::ContactModel,
    sink: &mut McapSink,
    csv: Option<&mut CsvRecorder>,
    stat_pairs: &mut Vec<(String, String)>,
    opts: &RunOptions,
    total_ledger: Option<&(crate::contact::TotalLedger, f64)>,
) -> Result<String, CommandError> {
    m.set_record_events(false);
    let last = m.finish_blow();
    for w in m.take_warnings() {
        eprintln!("warning: {w}");
        let _ = sink.log(last.end_s, LogLevel::Warning, &w);
    }
    if last.index > 0 {
        // like the failure log: a write error here resurfaces in `finish`
        let _ = sink.log(last.end_s, LogLevel::Info, &blow_message(&last));
        if let Some(c) = csv {
            c.contact_blow(&last).map_err(CommandError::Output)?;
        }
    }
    let st = m.stats();
    let mut summary = format!(
        "contact model (string load \"{}\"): {} blows; transitions piston-bit {}, {} {}, bit-rock {}; active-set iterations {}, fallbacks {}\nlast blow ({}): piston {:.2} J, into string {:.2} J, into rock {:.2} J, rebound {:.2} J, peak {} force {:.4e} N, string impulse {:.4e} N s, depth drilled {:.4e} m",
        m.spec().string_load.name(),
        last.index,
        st.transitions[0],
        m.interface_name(1),
        st.transitions[1],
        st.transitions[2],
        st.iterations,
        st.fallbacks,
        if last.end_s - last.start_s < m.spec().period_s - 0.5 * m.dt_s() {
            "partial"
        } else {
            "complete"
        },
        last.piston_energy_j,
        last.string_energy_j,
        last.rock_energy_j,
        last.rebound_energy_j,
        m.interface_name(1),
        last.peak_string_force_n,
        last.string_impulse_n_s,
        last.depth_m
    );
    // The blow's ledger: what the piston brought against what went to the string, the rock
    // and the rebound. A resolved contact closes it to the few per cent the bit keeps; an
    // unresolved one creates energy, and says so here.
    let created =
        last.string_energy_j + last.rock_energy_j + last.rebound_energy_j - last.piston_energy_j;
    let rel = created / last.piston_energy_j.abs().max(f64::MIN_POSITIVE);
    summary.push_str(&format!(
        "\ncontact energy ledger (last blow): string + rock + rebound - piston = {created:.2} J ({:+.2} % of the piston's {:.2} J)",
        100.0 * rel,
        last.piston_energy_j
    ));
    if let Some((t, worst)) = total_ledger {
        let _ = sink.log(last.end_s, LogLevel::Info, &t.line());
        summary.push('\n');
        summary.push_str(&t.line());
        summary.push_str(&format!(" (largest over the samples {worst:.2e})"));
    }
    for (i, n) in st.chattering_blows.iter().enumerate() {
        if *n > 0 {
            summary.push_str(&format!(
                "\nwarning: the {} contact chattered (more than {} closings) in {n} of {} blows",
                m.interface_name(i),
                crate::contact::MAX_CLOSINGS_PER_BLOW,
                last.index
            ));
        }
    }
    if rel > CONTACT_LEDGER_TOLERANCE && last.index > 0 {
        let w = format!("the contact model created {created:.2} J in the last blow ({:+.1} % of the piston's energy): the run is not energy-consistent", 100.0 * rel);
        if opts.progress {
            eprintln!("warning: {w}");
        }
        let _ = sink.log(last.end_s, LogLevel::Warning, &w);
    }
    stat_pairs.push((
        "contact_last_blow_energy_created_j".into(),
        format!("{created:e}"),
    ));
    let names = ["piston_bit", "bit_string", "bit_rock"];
    for (name, n) in names.iter().zip(st.transitions) {
        stat_pairs.push((format!("contact_transitions_{name}"), n.to_string()));
    }
    stat_pairs.push((
        "contact_active_set_iterations".into(),
        st.iterations.to_string(),
    ));
    stat_pairs.push(("contact_fallbacks".into(), st.fallbacks.to_string()));
    stat_pairs.push((
        "contact_launches_in_contact".into(),
        st.launches_in_contact.to_string(),
    ));
    stat_pairs.push(("contact_blows".into(), last.index.to_string()));
    if let Some((t, worst)) = total_ledger {
        stat_pairs.push((
            "contact_total_energy_in_j".into(),
            format!("{:e}", t.work_in_j),
        ));
        stat_pairs.push((
            "contact_total_energy_residual_j".into(),
            format!("{:e}", t.residual_j),
        ));
        stat_pairs.push((
            "contact_total_energy_max_relative_residual".into(),
            format!("{worst:e}"),
        ));
    }
    for (name, n) in names.iter().zip(st.chattering_blows) {
        stat_pairs.push((format!("contact_chattering_blows_{name}"), n.to_string()));
    }
    stat_pairs.push(("depth_drilled_m".into(), format!("{:e}", last.depth_m)));
    Ok(summary)
}

/// The texts of the setup display for the two formulations the driver may choose.
fn setup_texts(case: &Case, spec: &crate::solver::RunSpec) -> (String, String) {
    let n = case.model.dof_count();
    let e = crate::solver::modal_setup_estimate(&case.model, spec);
    (
        format!(
            "modal basis: {n} modes of the {n}-DOF pencil ({}, ~{:.1} s, ~{:.0} MB)",
            e.method,
            e.time_s,
            e.memory_bytes / 1e6
        ),
        format!("physical formulation: {n} DOF, tridiagonal M, C, K (factorised once)"),
    )
}

/// What `run` prints before the loop: the checks' warnings and the estimate (with `progress`),
/// the energy check of a prescribed force; returns the energy report and its warning.
fn announce(
    s: &Scenario,
    case: &Case,
    opts: &RunOptions,
    warnings: &[&String],
    estimate_line: &str,
) -> (
    Option<crate::analytic::energy::EnergyReport>,
    Option<String>,
) {
    if opts.progress {
        // what `check` says, repeated where the user looks (stderr, not only /log), and the
        // estimate, before the long part of the setup
        for w in warnings {
            eprintln!("warning: {w}");
        }
        eprintln!("{estimate_line}");
    }
    // --- energy consistency (issue 18, docs/physics.md §8): the steady work of a prescribed
    // periodic force per blow, against the hammer's blow energy (`[hammer]`) ---
    let energy = match &case.forcing {
        CaseForcing::Prescribed(_) => {
            crate::analytic::energy::energy_report(s, s.blow_energy_j).ok()
        }
        CaseForcing::Contact(_) => None,
    };
    let energy_warning = energy.as_ref().and_then(|e| e.warning());
    if let Some(e) = &energy {
        if opts.progress {
            eprintln!("{}", e.line());
        }
    }
    if let Some(w) = &energy_warning {
        eprintln!("{w}");
    }
    (energy, energy_warning)
}

/// Builds the case and its run spec, showing the stages (sizes) of the setup.
fn build_case(
    s: &Scenario,
    plan: Plan,
    duration: f64,
    est: &super::estimate::Estimate,
    progress: &Progress,
    stop: Option<&StopFlag>,
) -> Result<(Case, crate::solver::RunSpec), CommandError> {
    // the one path from scenario to run (the model is built only after the estimate passed)
    let case = Case::with_plan(s, plan);
    stopped(stop)?;
    let model = &case.model;
    let spec = case.run_spec(&RunSettings {
        duration_s: duration,
        sample_every: case.sample_every(None),
        field_every: case.field_every(),
        dense_from_s: f64::INFINITY,
        field_stride: field_stride(model.mesh().node_count()),
    });
    validate(model, &spec).map_err(|source| CommandError::SolverFor {
        file: s.file.clone(),
        source,
    })?;
    progress.stage(&format!(
        "scenario \"{}\": string {} m, dt = {:.4e} s ({}), {:.0} steps",
        s.name,
        s.string.length_m(),
        case.plan.dt_s,
        case.plan.method_name,
        est.steps
    ));
    progress.stage(&format!(
        "model: {} elements (longest {:.4e} m), {} nodes, {} DOF, {} probes; samples every {} steps, field snapshots ({} points) every {} steps",
        model.mesh().element_count(),
        model.mesh().max_element_length_m(),
        model.mesh().node_count(),
        model.dof_count(),
        case.probes.len(),
        spec.sample_every,
        crate::solver::field_nodes(model.mesh().node_count(), spec.field_stride).len(),
        spec.field_every
    ));
    Ok((case, spec))
}

/// The setup's warnings and energy check, in `/log` at t = 0.
fn log_setup(
    sink: &mut McapSink,
    plan_warnings: &[String],
    energy: Option<&crate::analytic::energy::EnergyReport>,
    energy_warning: Option<&str>,
) -> Result<(), CommandError> {
    for w in plan_warnings {
        sink.log(0.0, LogLevel::Warning, w)
            .map_err(CommandError::Output)?;
    }
    if let Some(e) = energy {
        sink.log(0.0, LogLevel::Info, &e.line())
            .map_err(CommandError::Output)?;
    }
    if let Some(w) = energy_warning {
        sink.log(0.0, LogLevel::Warning, w)
            .map_err(CommandError::Output)?;
    }
    Ok(())
}

/// Runs a scenario: validates everything, creates the MCAP file, integrates, finishes the file
/// (also when interrupted or failed) and returns the report.
pub fn run(
    s: &Scenario,
    opts: &RunOptions,
    stop: Option<&StopFlag>,
) -> Result<RunReport, CommandError> {
    let t0 = Instant::now();
    // The outputs first (never an input, never through a link: issue 15), before any work.
    let (pending, counts_pending) = super::outputs::prepare_run_outputs(s, opts)?;
    let csv_files = prepare_csv(s, opts, &pending, counts_pending.as_ref())?;
    // --live on anything but loopback needs --live-public (issue 15)
    let live_warning = opts
        .live
        .as_ref()
        .map(|l| l.exposure())
        .transpose()?
        .flatten();
    // --- validate every input before any file is created ---
    let (s, duration) = resolve(s, opts)?;
    let plan = crate::discretisation::scenario_plan(&s);
    if duration < plan.dt_s {
        return Err(usage(
            "--duration",
            duration,
            &format!("must be >= the time step dt = {:e} s", plan.dt_s),
        ));
    }
    // --- the estimate (issue 15): hard limits always, soft limits unless --yes ---
    let mut est = super::estimate::estimate(&s, &plan, duration);
    if opts.exact_envelope {
        est = est.with_exact_envelope(&s);
    }
    est.check(duration, opts.yes)?;
    let contact_warning = super::estimate::check_contact(&s, &plan, opts.allow_unresolved)?;
    stopped(stop)?;
    // an address that cannot be bound is bad input: before the setup display
    let live = start_live(opts)?;
    let mut progress = Progress::new(duration, opts.progress);
    let (case, spec) = build_case(&s, plan, duration, &est, &progress, stop)?;
    let path = pending.path().to_path_buf();
    let (info, layout) = run_info(&s, &case, &spec, duration);
    let warnings: Vec<&String> = case
        .plan
        .warnings
        .iter()
        .chain(&contact_warning)
        .chain(&live_warning)
        .collect();
    let (energy, energy_warning) = announce(&s, &case, opts, &warnings, &est.line(duration));
    let mut sink =
        McapSink::create_pending(pending, &info, &layout).map_err(CommandError::Output)?;
    attach_live(&mut sink, live, opts, stop);
    log_setup(
        &mut sink,
        &case.plan.warnings,
        energy.as_ref(),
        energy_warning.as_deref(),
    )?;
    // --- contact model (issue 6): the bottom force comes from the piston-bit-rock model ---
    let mut contact = contact_model(&case, &mut sink)?;
    let mut csv = csv_files
        .map(|f| CsvRecorder::create(f, &layout.probe_names, case.period_s(), contact.is_some()))
        .transpose()
        .map_err(CommandError::Output)?;
    let (setup_modal, setup_physical) = setup_texts(&case, &spec);
    let mut obs = McapObserver {
        sink: &mut sink,
        period_s: case.period_s(),
        next_blow: 0,
        progress: &mut progress,
        setup_modal,
        setup_physical,
        csv: csv.as_mut(),
        total: None,
        probe_names: case.probes.iter().map(|p| p.name.clone()).collect(),
        envelope: None,
        exact_extrema: opts.exact_extrema,
        exact_envelope: opts.exact_envelope,
    };
    // the executor: its stop reason and its own statistics (also after a failure)
    let execution = case.execute(&spec, contact.as_mut(), &mut obs, stop);
    // --- end contact model ---
    let total_ledger = obs.total;
    let envelope = obs.envelope.take();
    drop(obs);
    let wall_s = t0.elapsed().as_secs_f64();
    let (status, stats, failure) = outcome(execution, &mut sink);
    progress.finish(stats.t_end_s);
    let failure = match failure {
        Some(SolverError::Observer(oe)) => match oe.downcast::<crate::output::OutputError>() {
            // The sink failed while writing (disk full, ...): report that error.
            Ok(e) => return Err(CommandError::Output(e)),
            Err(oe) => Some(SolverError::Observer(oe)),
        },
        f => f,
    };
    let peak = peak_rss_kib();
    let mut stat_pairs = stat_pairs(&stats, wall_s, peak);
    // --- contact model (issue 6): counters and the last blow ---
    let contact_summary = match contact.as_mut() {
        Some(m) => Some(finish_contact(
            m,
            &mut sink,
            csv.as_mut(),
            &mut stat_pairs,
            opts,
            total_ledger.as_ref(),
        )?),
        None => None,
    };
    // --- end contact model ---
    let envelope_summary = envelope.as_ref().map(envelope_line);
    let yield_summary = envelope
        .as_ref()
        .and_then(|e| yield_margins(&s, &case, e, &mut sink, &mut stat_pairs, opts));
    let counts = sink
        .finish(&status, &stat_pairs)
        .map_err(CommandError::Output)?;
    if let Some(c) = csv {
        c.finish(stats.t_end_s, case.plan.dt_s)
            .map_err(CommandError::Output)?;
    }
    if let Some(p) = counts_pending {
        p.write_all_and_commit(counts_json(&counts).as_bytes(), "the counts")?;
    }
    if let Some(e) = failure {
        return Err(CommandError::Solver(e));
    }
    Ok(RunReport {
        path,
        stats,
        counts,
        wall_s,
        plan: case.plan.clone(),
        peak_rss_kib: peak,
        contact_summary,
        yield_summary,
        envelope_summary,
    })
}

/// The summary line of the envelope: what it is taken over, its largest tension and
/// compression with depth and time.
fn envelope_line(e: &crate::solver::EnvelopeRecord) -> String {
    let at_max = |v: &[f64], t: &[f64]| {
        (0..v.len())
            .fold(None, |b: Option<usize>, i| match b {
                Some(k) if v[k] >= v[i] => Some(k),
                _ => Some(i),
            })
            .map_or((f64::NAN, f64::NAN, f64::NAN), |i| {
                (v[i], e.depth_m.get(i).copied().unwrap_or(f64::NAN), t[i])
            })
    };
    let (ten, xt, tt) = at_max(&e.max_tension_pa, &e.t_max_tension_s);
    let (com, xc, tc) = at_max(&e.max_compression_pa, &e.t_max_compression_s);
    let over = if e.every_step {
        format!(
            "over every step ({} states) at {} nodes",
            e.steps,
            e.depth_m.len()
        )
    } else {
        format!(
            "over {} field snapshots at {} field nodes (a peak between snapshots is not seen; --exact-envelope: every step)",
            e.snapshots,
            e.depth_m.len()
        )
    };
    format!(
        "envelope {over}: max tension {:.3} MPa at {xt:.3} m (t = {tt:.6} s), max compression {:.3} MPa at {xc:.3} m (t = {tc:.6} s)",
        ten / 1e6,
        com / 1e6
    )
}

/// The yield margin of every section that declares `yield_strength_pa` (issue 18 item 3):
/// yield strength over the largest |stress| of the run's envelope at the section's field nodes
/// (tension or compression, over the field snapshots or every step: `/envelope`). A margin below 1 is a
/// warning on stderr and in `/log`. Returns the summary lines, `None` if no section declares one.
fn yield_margins(
    s: &Scenario,
    case: &Case,
    env: &crate::solver::EnvelopeRecord,
    sink: &mut McapSink,
    stat_pairs: &mut Vec<(String, String)>,
    opts: &RunOptions,
) -> Option<String> {
    let sections = s.string.sections();
    if s.yield_strength_pa.iter().all(Option::is_none)
        || s.yield_strength_pa.len() != sections.len()
    {
        return None;
    }
    let nodes = case.model.mesh().nodes_m();
    let mut lines = Vec::new();
    let mut top = 0.0;
    for (i, (sec, y)) in sections.iter().zip(&s.yield_strength_pa).enumerate() {
        let bottom = top + sec.length_m;
        // nodes on the section, its two ends included (a shared end belongs to both)
        let tol = 1e-9 * s.string.length_m();
        let worst = env
            .node_index
            .iter()
            .enumerate()
            .filter(|&(_, &n)| nodes[n] >= top - tol && nodes[n] <= bottom + tol)
            .map(|(k, _)| env.max_tension_pa[k].max(env.max_compression_pa[k]))
            .fold(0.0f64, f64::max);
        let name = format!("section {i} ({top:.2}-{bottom:.2} m)");
        top = bottom;
        let Some(y) = *y else { continue };
        let margin = y / worst;
        let mut line = format!(
            "yield margin of {name}: yield {:.1} MPa / max |stress| {:.3} MPa = {margin:.3} ({})",
            y / 1e6,
            worst / 1e6,
            if env.every_step {
                format!("envelope over every step, {} states", env.steps)
            } else {
                format!("envelope over {} field snapshots; the stress between snapshots is not seen: raise [output] field_rate_hz or use --exact-envelope", env.snapshots)
            }
        );
        stat_pairs.push((format!("yield_margin_section_{i}"), format!("{margin:e}")));
        if margin < 1.0 {
            let w = format!("{name} exceeds its yield strength: max |stress| {:.3} MPa > yield {:.1} MPa (margin {margin:.3})", worst / 1e6, y / 1e6);
            if opts.progress {
                eprintln!("warning: {w}");
            }
            let _ = sink.log(env.t_s, LogLevel::Warning, &w);
            line.push_str(" EXCEEDED");
        }
        lines.push(line);
    }
    Some(lines.join("\n"))
}

/// The summary printed at the end of a run.
pub fn summary(r: &RunReport) -> String {
    use std::fmt::Write;
    let mut o = String::new();
    let st = &r.stats;
    let _ = writeln!(
        o,
        "wrote {} ({})",
        r.path.display(),
        if st.interrupted {
            "INTERRUPTED: holds the run up to the stop"
        } else {
            "complete"
        }
    );
    let _ = writeln!(
        o,
        "steps {} x {} DOF ({} formulation), dt = {:.4e} s, simulated {:.4} s",
        st.steps, st.dofs, st.formulation, r.plan.dt_s, st.t_end_s
    );
    let _ = writeln!(
        o,
        "wall time {:.2} s (setup {:.2} s, loop {:.2} s), {:.2} ns per DOF-step",
        r.wall_s, st.setup_s, st.loop_s, st.ns_per_dof_step
    );
    let _ = writeln!(
        o,
        "peak |stress|: probes {:.3} MPa{}, field snapshots {:.3} MPa",
        st.peak_probe_stress_pa / 1e6,
        if st.extrema_periods > 0 {
            format!(
                " (every step, {} blow periods in /extrema; {} steps refined)",
                st.extrema_periods, st.extrema_refined_steps
            )
        } else {
            " (at the probe samples: --no-exact-extrema)".to_string()
        },
        st.peak_field_stress_pa / 1e6
    );
    let _ = writeln!(
        o,
        "energy balance{}: max |residual| / energy = {:.2e}",
        if r.contact_summary.is_some() {
            " of the string (the contact ledger is below)"
        } else {
            ""
        },
        st.max_relative_residual
    );
    let counts: Vec<String> = r.counts.0.iter().map(|(k, v)| format!("{k} {v}")).collect();
    let _ = writeln!(o, "messages: {}", counts.join(", "));
    if let Some(p) = r.peak_rss_kib {
        let _ = writeln!(o, "peak memory (VmHWM): {} KiB", p);
    }
    if let Some(c) = &r.contact_summary {
        let _ = writeln!(o, "{c}");
    }
    if let Some(e) = &r.envelope_summary {
        let _ = writeln!(o, "{e}");
    }
    if let Some(y) = &r.yield_summary {
        let _ = writeln!(o, "{y}");
    }
    o
}

/// Per-channel counts as a JSON object (`{"/energy": 10, ...}`).
pub fn counts_json(c: &crate::output::ChannelCounts) -> String {
    let items: Vec<String> = c.0.iter().map(|(k, v)| format!("\"{k}\": {v}")).collect();
    format!("{{{}}}\n", items.join(", "))
}
