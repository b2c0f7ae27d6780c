//! Writes a synthetic dthsim run to an MCAP file, for manual checks in Foxglove and for CI.
//!
//! The field is a sum of the first three free-free modes of §2 of the physics notes,
//! `u(x,t) = sum_i A_i cos(i pi x / l) sin(omega_i t)`, `omega_i = i pi a / l`, with the stress
//! `sigma = E u_x` and velocity `v = u_t` of those shapes; the bottom force is the printed
//! quartic pulse of Eq. 22 repeated every `T = 0.05 s`. The numbers are illustrative only.
//!
//! Usage: `cargo run --release --example mcap_demo -- OUT.mcap [--fields N] [--nodes N]
//! [--interrupt-at-s T]`. Prints the per-topic message counts as JSON on stdout.

use std::path::PathBuf;

use clap::Parser;
use dthsim::output::{
    EnergySample, FieldSample, Layout, LogLevel, McapSink, ProbeSample, RigidSample, RunInfo,
    RunStatus,
};

#[derive(Parser)]
struct Args {
    /// Output MCAP file.
    out: PathBuf,
    /// Number of output steps (each writes field, scene, probes, force, energy, rigid).
    #[arg(long, default_value_t = 6000)]
    fields: u64,
    /// Number of field nodes.
    #[arg(long, default_value_t = 129)]
    nodes: usize,
    /// Stop at this simulated time and finish the file as interrupted.
    #[arg(long)]
    interrupt_at_s: Option<f64>,
}

const E_PA: f64 = 2.06e11;
const WAVE_SPEED_M_S: f64 = 5122.70;
const LENGTH_M: f64 = 128.07;
const PERIOD_S: f64 = 0.05;
const PULSE_S: f64 = 3.5e-4;
const OUTPUT_DT_S: f64 = 2.0e-5;

/// Eq. 22 of the paper: bit force during one pulse, newtons.
fn pulse_n(tau: f64) -> f64 {
    if (0.0..PULSE_S).contains(&tau) {
        (((-1.81e20 * tau + 2.13e17) * tau - 9.08e13) * tau + 1.35e10) * tau - 22086.49
    } else {
        0.0
    }
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let n = args.nodes.max(2);
    let depth: Vec<f64> = (0..n)
        .map(|k| LENGTH_M * k as f64 / (n - 1) as f64)
        .collect();
    let probe_depth = vec![0.3 * LENGTH_M, 0.5 * LENGTH_M, LENGTH_M];
    let info = RunInfo {
        scenario_name: "mcap_demo".to_string(),
        scenario_path: "examples/mcap_demo.toml".to_string(),
        scenario_toml: format!(
            "# synthetic demo scenario\nname = \"mcap_demo\"\nlength_m = {LENGTH_M}\nnodes = {n}\n"
        ),
        dthsim_version: env!("CARGO_PKG_VERSION").to_string(),
        discretisation: vec![
            ("nodes".to_string(), n.to_string()),
            ("output_dt_s".to_string(), format!("{OUTPUT_DT_S:?}")),
            ("method".to_string(), "synthetic modal sum".to_string()),
        ],
    };
    let layout = Layout {
        string_length_m: LENGTH_M,
        node_depth_m: depth.clone(),
        probe_depth_m: probe_depth.clone(),
        probe_names: vec!["x0.3l".into(), "mid".into(), "bottom".into()],
    };
    let mut sink = McapSink::create(&args.out, &info, &layout)?;

    let amplitudes_m = [2.0e-5, 8.0e-6, 4.0e-6];
    let (mut u, mut v, mut s) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let (mut pu, mut pv, mut ps) = (vec![0.0; 3], vec![0.0; 3], vec![0.0; 3]);
    let fill = |x: f64, t: f64| {
        let (mut u, mut v, mut s) = (0.0, 0.0, 0.0);
        for (i, a) in amplitudes_m.iter().enumerate() {
            let k = (i + 1) as f64 * std::f64::consts::PI / LENGTH_M;
            let w = k * WAVE_SPEED_M_S;
            u += a * (k * x).cos() * (w * t).sin();
            v += a * w * (k * x).cos() * (w * t).cos();
            s += -E_PA * a * k * (k * x).sin() * (w * t).sin();
        }
        (u, v, s)
    };
    let mut work_j = 0.0;
    let mut in_contact = false;
    let mut status = RunStatus::Complete;
    for step in 0..args.fields {
        let t = step as f64 * OUTPUT_DT_S;
        if let Some(stop) = args.interrupt_at_s {
            if t >= stop {
                status = RunStatus::Interrupted { at_time_s: t };
                break;
            }
        }
        let tau = t % PERIOD_S;
        let force = pulse_n(tau);
        let contact = force > 0.0;
        if tau < OUTPUT_DT_S {
            sink.log(
                t,
                LogLevel::Info,
                &format!("blow {}", (t / PERIOD_S).round()),
            )?;
        }
        if contact != in_contact {
            let what = if contact {
                "contact closed"
            } else {
                "contact opened"
            };
            sink.log(t, LogLevel::Info, what)?;
            in_contact = contact;
        }
        for k in 0..n {
            (u[k], v[k], s[k]) = fill(depth[k], t);
        }
        for k in 0..3 {
            (pu[k], pv[k], ps[k]) = fill(probe_depth[k], t);
        }
        let rigid_v = 130.415 / (7850.0 * 0.0057 * LENGTH_M) * (t / PERIOD_S).floor();
        work_j += force * rigid_v * OUTPUT_DT_S;
        sink.write_field(
            t,
            &FieldSample {
                u_rel_m: &u,
                v_rel_m_s: &v,
                stress_pa: &s,
            },
        )?;
        sink.write_probes(
            t,
            &ProbeSample {
                u_rel_m: &pu,
                v_rel_m_s: &pv,
                stress_pa: &ps,
            },
        )?;
        sink.write_force(t, force)?;
        sink.write_energy(
            t,
            &EnergySample {
                kinetic_relative_j: 1.0,
                kinetic_rigid_j: 0.5 * 7850.0 * 0.0057 * LENGTH_M * rigid_v * rigid_v,
                strain_j: 1.0,
                dissipated_j: 0.0,
                external_work_j: work_j,
                residual_j: 0.0,
            },
        )?;
        sink.write_rigid(
            t,
            &RigidSample {
                displacement_m: rigid_v * tau,
                velocity_m_s: rigid_v,
                acceleration_m_s2: force / (7850.0 * 0.0057 * LENGTH_M),
            },
        )?;
        if step == 1000 {
            sink.log(t, LogLevel::Warning, "synthetic warning at step 1000")?;
        }
    }
    let stats = vec![("output_steps".to_string(), args.fields.to_string())];
    let counts = sink.finish(&status, &stats)?;
    let body: Vec<String> = counts
        .0
        .iter()
        .map(|(topic, c)| format!("\"{topic}\":{c}"))
        .collect();
    println!("{{{}}}", body.join(","));
    Ok(())
}
