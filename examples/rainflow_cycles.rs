//! Prints the rainflow cycles (dthsim::fatigue, ASTM E1049-85 §5.4.4) of a signal read from a
//! file with one number per line, as `range,mean,count,start,end` with round-trip floats.
//! Used by `tools/rainflow_check.py` to compare with the PyPI `rainflow` package.
//!
//! `cargo run --release --example rainflow_cycles -- SIGNAL.txt`

use std::process::ExitCode;

fn main() -> ExitCode {
    let Some(path) = std::env::args().nth(1) else {
        eprintln!("usage: rainflow_cycles SIGNAL.txt (one number per line)");
        return ExitCode::from(2);
    };
    let text = match std::fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("{path}: cannot read: {e}");
            return ExitCode::from(2);
        }
    };
    let mut signal = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        match line.parse::<f64>() {
            Ok(v) if v.is_finite() => signal.push(v),
            _ => {
                eprintln!("{path}:{}: `{line}` is not a finite number", k + 1);
                return ExitCode::from(2);
            }
        }
    }
    for c in dthsim::fatigue::rainflow(&signal) {
        println!(
            "{:?},{:?},{:?},{},{}",
            c.range, c.mean, c.count, c.start, c.end
        );
    }
    ExitCode::SUCCESS
}
