//! The one-call library API: a scenario to its histories in memory.
//!
//!     cargo run --release --example one_call -- scenarios/paper-l4-60m.toml 0.2
//!
//! Prints the peak |stress| at each probe, the bottom force's peak and the energy residual.

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .unwrap_or_else(|| "scenarios/paper-l4-60m.toml".into());
    let duration: f64 = match args.next() {
        Some(d) => d.parse()?,
        None => 0.2,
    };
    let scenario = dthsim::scenario::Scenario::load(path.as_ref())?;
    let options = dthsim::Options {
        duration_s: Some(duration),
        ..Default::default()
    };
    let r = dthsim::run(&scenario, &options)?;
    println!(
        "{}: {} samples over {duration} s (dt = {:e} s, {} elements)",
        scenario.name,
        r.t_s.len(),
        r.dt_s,
        r.elements
    );
    for (i, name) in r.probe_names.iter().enumerate() {
        println!(
            "  probe {name:>8} at {:8.3} m: peak |stress| {:9.3} MPa",
            r.probe_depth_m[i],
            r.peak_abs_stress_pa(i) / 1e6
        );
    }
    let f_peak = r.force_n.iter().fold(0.0f64, |m, f| m.max(f.abs()));
    let res = r.residual_j.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    println!(
        "  peak |bottom force| {:.1} kN; largest |energy residual| {res:.3e} J",
        f_peak / 1e3
    );
    Ok(())
}
