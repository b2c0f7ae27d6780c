//! `dthsim run`: integrate a scenario in time and stream the result to an MCAP file.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

use crate::discretisation::Plan;
use crate::output::{
    EnergySample, FieldSample, Layout, LogLevel, McapSink, ProbeSample, RigidSample, RunInfo,
    RunStatus,
};
use crate::scenario::Scenario;
use crate::solver::{validate, FieldFrame, Observer, RunStats, Sample, StopFlag};

use super::CommandError;
use crate::case::{Case, CaseForcing, RunSettings};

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
    /// Show a progress bar (when stderr is a terminal).
    pub progress: bool,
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

struct McapObserver<'a> {
    sink: &'a mut McapSink,
    /// Impact period for the per-blow log events, and the next blow's index.
    period_s: Option<f64>,
    next_blow: u64,
    progress: Option<&'a indicatif::ProgressBar>,
    error: Option<crate::output::OutputError>,
    /// The contact model's shared state (runs with `bottom.kind = "contact"`).
    contact: Option<crate::contact::MonitorHandle>,
    /// Probe names (per-blow extrema log) and the run's envelope (summary, yield margins).
    probe_names: Vec<String>,
    envelope: Option<crate::solver::EnvelopeRecord>,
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
    fn keep<T>(&mut self, r: Result<T, crate::output::OutputError>) -> Result<(), String> {
        r.map(|_| ()).map_err(|e| {
            let msg = e.to_string();
            self.error = Some(e);
            msg
        })
    }
}

impl Observer for McapObserver<'_> {
    fn extrema_period_s(&self) -> Option<f64> {
        // A run without a blow period: one record over the whole run.
        Some(self.period_s.unwrap_or(f64::MAX))
    }

    fn extrema(&mut self, e: &crate::solver::ExtremaRecord) -> Result<(), String> {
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

    fn envelope(&mut self, e: &crate::solver::EnvelopeRecord) -> Result<(), String> {
        let r = self.sink.write_envelope(&crate::output::EnvelopeSample {
            t_s: e.t_s,
            max_tension_pa: &e.max_tension_pa,
            t_max_tension_s: &e.t_max_tension_s,
            max_compression_pa: &e.max_compression_pa,
            t_max_compression_s: &e.t_max_compression_s,
            snapshots: e.snapshots,
        });
        self.envelope = Some(e.clone());
        self.keep(r)
    }

    fn sample(&mut self, s: &Sample) -> Result<(), String> {
        if let Some(t_period) = self.period_s {
            while self.next_blow as f64 * t_period <= s.t_s {
                let msg = format!(
                    "blow {} at t = {:.6} s",
                    self.next_blow + 1,
                    self.next_blow as f64 * t_period
                );
                let r = self.sink.log(s.t_s, LogLevel::Info, &msg);
                self.keep(r)?;
                self.next_blow += 1;
            }
        }
        // --- contact model (issue 6): events, per-blow figures, /contact ---
        if let Some(handle) = self.contact.clone() {
            let mut m = handle.borrow_mut();
            for e in m.events.drain(..) {
                let msg = format!(
                    "{} contact {} at t = {:.7} s",
                    e.interface.name(),
                    if e.closed { "closed" } else { "opened" },
                    e.t_s
                );
                let r = self.sink.log(s.t_s, LogLevel::Info, &msg);
                self.keep(r)?;
            }
            for b in m.blows.drain(..) {
                let msg = blow_message(&b);
                let r = self.sink.log(s.t_s, LogLevel::Info, &msg);
                self.keep(r)?;
            }
            let c = m.latest;
            drop(m);
            let r = self.sink.write_contact(
                s.t_s,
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
                },
            );
            self.keep(r)?;
        }
        // --- end contact model ---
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
        self.keep(r)
    }

    fn field(&mut self, f: &FieldFrame) -> Result<(), String> {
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
        if let Some(p) = self.progress {
            p.set_position((t_s * 1000.0) as u64);
        }
    }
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
    // --live on anything but loopback needs --live-public (issue 15)
    let live_warning = opts
        .live
        .as_ref()
        .map(|l| l.exposure())
        .transpose()?
        .flatten();
    // --- validate every input before any file is created ---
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
    let plan = crate::discretisation::scenario_plan(&s);
    if duration < plan.dt_s {
        return Err(usage(
            "--duration",
            duration,
            &format!("must be >= the time step dt = {:e} s", plan.dt_s),
        ));
    }
    // --- the estimate (issue 15): hard limits always, soft limits unless --yes ---
    let est = super::estimate::estimate(&s, &plan, duration);
    est.check(duration, opts.yes)?;
    let contact_warning = super::estimate::check_contact(&s, &plan, opts.allow_unresolved)?;
    stopped(stop)?;
    // the one path from scenario to run (the model is built only after the estimate passed)
    let case = Case::with_plan(&s, plan);
    let plan = &case.plan;
    stopped(stop)?;
    let model = &case.model;
    let (sample_every, field_every) = (case.sample_every(None), case.field_every());
    let probes = &case.probes;
    let spec = case.run_spec(&RunSettings {
        duration_s: duration,
        sample_every,
        field_every,
        dense_from_s: f64::INFINITY,
        field_stride: field_stride(model.mesh().node_count()),
    });
    validate(model, &spec).map_err(|source| CommandError::SolverFor {
        file: s.file.clone(),
        source,
    })?;
    let path = pending.path().to_path_buf();

    // --- the output file ---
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
            ("sample_every_steps".into(), sample_every.to_string()),
            ("field_every_steps".into(), field_every.to_string()),
            ("field_node_stride".into(), stride.to_string()),
        ],
    };
    let layout = Layout {
        string_length_m: s.string.length_m(),
        node_depth_m: field_depths.clone(),
        probe_depth_m: probes.iter().map(|p| p.depth_m).collect(),
        probe_names: probes.iter().map(|p| p.name.clone()).collect(),
    };
    // The live server first: an address that cannot be bound is bad input, before any file.
    #[cfg(feature = "live")]
    let live = match &opts.live {
        Some(l) => Some(
            crate::output::LiveServer::start(&l.host, l.port)
                .map_err(|e| usage("--live", format!("{}:{}", l.host, l.port), &e.to_string()))?,
        ),
        None => None,
    };
    #[cfg(not(feature = "live"))]
    if opts.live.is_some() {
        return Err(usage(
            "--live",
            "(given)",
            "this dthsim was built without the `live` feature",
        ));
    }
    if opts.progress {
        // what `check` says, repeated where the user looks (stderr, not only /log), and the
        // estimate, before the long part of the setup
        for w in plan
            .warnings
            .iter()
            .chain(&contact_warning)
            .chain(&live_warning)
        {
            eprintln!("warning: {w}");
        }
        eprintln!("{}", est.line(duration));
    }
    // --- energy consistency (issue 18, docs/physics.md §8): the steady work of a prescribed
    // periodic force per blow, against the hammer's blow energy (`[hammer]`) ---
    let energy = match &case.forcing {
        CaseForcing::Prescribed(_) => {
            crate::analytic::energy::energy_report(&s, s.blow_energy_j).ok()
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
    let mut sink =
        McapSink::create_pending(pending, &info, &layout).map_err(CommandError::Output)?;
    #[cfg(feature = "live")]
    if let (Some(server), Some(l)) = (live, &opts.live) {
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
    for w in &plan.warnings {
        sink.log(0.0, LogLevel::Warning, w)
            .map_err(CommandError::Output)?;
    }
    if let Some(e) = &energy {
        sink.log(0.0, LogLevel::Info, &e.line())
            .map_err(CommandError::Output)?;
    }
    if let Some(w) = &energy_warning {
        sink.log(0.0, LogLevel::Warning, w)
            .map_err(CommandError::Output)?;
    }
    let bar = (opts.progress && std::io::stderr().is_terminal()).then(|| {
        let b = indicatif::ProgressBar::new((duration * 1000.0) as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} simulated {pos} / {len} ms [{bar:40}] {per_sec} sim-ms/s, ETA {eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
        );
        b
    });
    // --- contact model (issue 6): the bottom force comes from the piston-bit-rock model ---
    let mut contact = match &case.forcing {
        CaseForcing::Contact(c) => {
            let m = crate::contact::ContactModel::new(c, plan.dt_s)
                .map_err(|e| usage("scenario [contact]", e.to_string(), "a valid contact model"))?;
            if let Some(dt_max) = m.suggested_max_dt_s() {
                if plan.dt_s > dt_max {
                    sink.log(
                        0.0,
                        LogLevel::Warning,
                        &format!(
                            "dt = {:e} s resolves the stiffest contact with fewer than 50 steps per half period; use integration.dt_s <= {dt_max:e} s",
                            plan.dt_s
                        ),
                    )
                    .map_err(CommandError::Output)?;
                }
            }
            m.monitor().borrow_mut().record_events = true;
            Some(m)
        }
        CaseForcing::Prescribed(_) => None,
    };
    let mut obs = McapObserver {
        sink: &mut sink,
        period_s: case.period_s(),
        next_blow: 0,
        progress: bar.as_ref(),
        error: None,
        contact: contact.as_ref().map(|m| m.monitor()),
        probe_names: spec.probes.iter().map(|p| p.name.clone()).collect(),
        envelope: None,
    };
    if let Some(m) = contact.as_mut() {
        m.set_keep_blows(false);
    }
    let result = case.simulate_with(&spec, contact.as_mut(), &mut obs, stop);
    // --- end contact model ---
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let write_error = obs.error.take();
    drop(obs);
    let wall_s = t0.elapsed().as_secs_f64();
    let (status, stats, failure) = match result {
        Ok(stats) if stats.interrupted => (
            RunStatus::Interrupted {
                at_time_s: stats.t_end_s,
            },
            stats,
            None,
        ),
        Ok(stats) => (RunStatus::Complete, stats, None),
        Err(e) => {
            let (at, step) = e.when().unwrap_or((0.0, 0));
            let _ = sink.log(at, LogLevel::Error, &e.to_string());
            // The loop's own statistics are lost with the error; record what is known.
            let stats = RunStats {
                steps: step,
                dofs: model.dof_count(),
                formulation: if matches!(s.damping, crate::scenario::Damping::Modal { .. }) {
                    "modal".into()
                } else {
                    "physical".into()
                },
                t_end_s: at,
                ..RunStats::default()
            };
            (
                RunStatus::Failed {
                    at_time_s: at,
                    reason: e.to_string(),
                },
                stats,
                Some(e),
            )
        }
    };
    if let Some(e) = write_error {
        // The sink failed while writing (disk full, ...): report that error.
        return Err(CommandError::Output(e));
    }
    let peak = peak_rss_kib();
    let stat_pairs = vec![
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
    ];
    // --- contact model (issue 6): counters and the last blow ---
    let mut stat_pairs = stat_pairs;
    let mut contact_summary = None;
    if let Some(m) = contact.as_mut() {
        m.monitor().borrow_mut().record_events = false;
        let last = m.finish_blow();
        if last.index > 0 {
            // like the failure log above: a write error here resurfaces in `finish`
            let _ = sink.log(last.end_s, LogLevel::Info, &blow_message(&last));
        }
        let st = m.stats();
        contact_summary = Some(format!(
            "contact model (string load \"{}\"): {} blows; transitions piston-bit {}, bit-string {}, bit-rock {}; active-set iterations {}, fallbacks {}\nlast blow ({}): piston {:.2} J, into string {:.2} J, into rock {:.2} J, rebound {:.2} J, peak bit-string force {:.4e} N, string impulse {:.4e} N s, depth drilled {:.4e} m",
            m.spec().string_load.name(),
            last.index,
            st.transitions[0],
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
            last.peak_string_force_n,
            last.string_impulse_n_s,
            last.depth_m
        ));
        // The blow's ledger: what the piston brought against what went to the string, the
        // rock and the rebound. A resolved contact closes it to the few per cent the bit
        // keeps; an unresolved one creates energy, and says so here.
        let created = last.string_energy_j + last.rock_energy_j + last.rebound_energy_j
            - last.piston_energy_j;
        let rel = created / last.piston_energy_j.abs().max(f64::MIN_POSITIVE);
        let ledger = format!(
            "contact energy ledger (last blow): string + rock + rebound - piston = {created:.2} J ({:+.2} % of the piston's {:.2} J)",
            100.0 * rel,
            last.piston_energy_j
        );
        if let Some(c) = contact_summary.as_mut() {
            c.push('\n');
            c.push_str(&ledger);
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
        stat_pairs.push(("depth_drilled_m".into(), format!("{:e}", last.depth_m)));
    }
    // --- end contact model ---
    let counts = sink
        .finish(&status, &stat_pairs)
        .map_err(CommandError::Output)?;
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
    })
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
            String::new()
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
    o
}

/// Per-channel counts as a JSON object (`{"/energy": 10, ...}`).
pub fn counts_json(c: &crate::output::ChannelCounts) -> String {
    let items: Vec<String> = c.0.iter().map(|(k, v)| format!("\"{k}\": {v}")).collect();
    format!("{{{}}}\n", items.join(", "))
}
