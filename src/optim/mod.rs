//! Derivative-free minimisation: the Nelder-Mead simplex method (Nelder and Mead, *A simplex
//! method for function minimization*, Computer Journal 7, 1965) with the standard coefficients
//! (reflection 1, expansion 2, contraction 1/2, shrink 1/2), as used by `dthsim calibrate` to fit
//! the contact model's stiffnesses (and bit mass) to the paper's pulse in log-parameters.
//!
//! Stopping rule: the spread of the simplex values falls to `1e-10 (1 + |f_best|)`, or the
//! evaluation budget is spent. The method has no convergence guarantee in general (McKinnon
//! 1998); callers restart it from several points (calibrate uses five starts).

/// Nelder-Mead on `f` from `x0` (any dimension) with initial steps `step`; returns the best
/// point, its value and the evaluations used.
pub fn nelder_mead(
    f: &mut dyn FnMut(&[f64]) -> f64,
    x0: &[f64],
    step: f64,
    max_evals: usize,
) -> (Vec<f64>, f64, usize) {
    let d = x0.len();
    let mut pts: Vec<(Vec<f64>, f64)> = Vec::with_capacity(d + 1);
    pts.push((x0.to_vec(), f(x0)));
    for i in 0..d {
        let mut x = x0.to_vec();
        x[i] += step;
        let v = f(&x);
        pts.push((x, v));
    }
    let mut evals = d + 1;
    let comb = |a: &[f64], b: &[f64], t: f64| -> Vec<f64> {
        a.iter().zip(b).map(|(a, b)| a + t * (b - a)).collect()
    };
    while evals < max_evals {
        pts.sort_by(|a, b| a.1.total_cmp(&b.1));
        if (pts[d].1 - pts[0].1).abs() <= 1e-10 * (1.0 + pts[0].1.abs()) {
            break;
        }
        let mut c = vec![0.0; d];
        for p in &pts[..d] {
            for (ci, xi) in c.iter_mut().zip(&p.0) {
                *ci += xi / d as f64;
            }
        }
        let worst = pts[d].clone();
        let xr = comb(&c, &worst.0, -1.0);
        let fr = f(&xr);
        evals += 1;
        if fr < pts[0].1 {
            let xe = comb(&c, &worst.0, -2.0);
            let fe = f(&xe);
            evals += 1;
            pts[d] = if fe < fr { (xe, fe) } else { (xr, fr) };
        } else if fr < pts[d - 1].1 {
            pts[d] = (xr, fr);
        } else {
            let xc = comb(&c, &worst.0, 0.5);
            let fc = f(&xc);
            evals += 1;
            if fc < worst.1 {
                pts[d] = (xc, fc);
            } else {
                let best = pts[0].0.clone();
                for p in pts.iter_mut().skip(1) {
                    p.0 = comb(&best, &p.0, 0.5);
                    p.1 = f(&p.0);
                    evals += 1;
                }
            }
        }
    }
    pts.sort_by(|a, b| a.1.total_cmp(&b.1));
    let (x, v) = pts.swap_remove(0);
    (x, v, evals)
}

#[cfg(test)]
mod tests {
    use super::nelder_mead;

    /// Rosenbrock's valley `(1 - x)^2 + 100 (y - x^2)^2`, minimum 0 at (1, 1), from the classic
    /// start (-1.2, 1). The stopping rule leaves the value at the 1e-10 level, so the point is
    /// within ~sqrt(1e-10 / lambda_min) of the minimum (the Hessian's small eigenvalue at
    /// (1, 1) is ~0.4): 1e-4 is a safe bound.
    #[test]
    fn rosenbrock_from_the_classic_start() {
        let mut f = |x: &[f64]| (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2);
        let (x, v, evals) = nelder_mead(&mut f, &[-1.2, 1.0], 0.5, 10_000);
        assert!(v < 1e-8, "f = {v}");
        assert!(
            (x[0] - 1.0).abs() < 1e-4 && (x[1] - 1.0).abs() < 1e-4,
            "{x:?}"
        );
        assert!(evals < 10_000, "converged before the budget: {evals}");
    }

    /// A shifted, scaled quadratic in five dimensions: minimum 3 at `c`.
    #[test]
    fn shifted_quadratic_in_five_dimensions() {
        let c = [0.5, -1.0, 2.0, 0.0, 3.0];
        let w = [1.0, 4.0, 0.5, 2.0, 10.0];
        let mut f = |x: &[f64]| {
            3.0 + x
                .iter()
                .zip(c.iter().zip(&w))
                .map(|(x, (c, w))| w * (x - c).powi(2))
                .sum::<f64>()
        };
        let (x, v, _) = nelder_mead(&mut f, &[0.0; 5], 1.0, 20_000);
        assert!((v - 3.0).abs() < 1e-8, "f = {v}");
        for (xi, ci) in x.iter().zip(&c) {
            assert!((xi - ci).abs() < 1e-3, "{x:?}");
        }
    }

    /// The budget is honoured: with 10 evaluations the search stops at or just past it (a
    /// shrink may finish its d evaluations) and returns the best point seen.
    #[test]
    fn budget_is_honoured() {
        let mut calls = 0usize;
        let mut f = |x: &[f64]| {
            calls += 1;
            x[0] * x[0] + x[1] * x[1]
        };
        let (_, v, evals) = nelder_mead(&mut f, &[5.0, 5.0], 1.0, 10);
        assert_eq!(evals, calls);
        // The last iteration may spend 2 + d evaluations (reflection, contraction, shrink of d
        // points) from at most 9.
        assert!(evals <= 9 + 2 + 2, "{evals}");
        assert!(v <= 50.0, "no worse than the start: {v}");
    }

    /// A one-dimensional parabola: the minimum is found to the stopping rule's accuracy.
    #[test]
    fn one_dimension() {
        let mut f = |x: &[f64]| (x[0] - 7.0).powi(2);
        let (x, v, _) = nelder_mead(&mut f, &[0.0], 1.0, 1000);
        assert!(v < 1e-9 && (x[0] - 7.0).abs() < 1e-4, "{x:?} {v}");
    }
}
