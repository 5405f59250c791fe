//! Limited-memory BFGS with a backtracking (Armijo) line search.
//!
//! Deterministic and allocation-light: the objective writes its gradient into
//! a caller-provided buffer and returns the value; a non-finite value rejects
//! the trial step.

/// Settings of one L-BFGS run.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LbfgsParams {
    /// Number of stored correction pairs.
    pub memory: usize,
    /// Maximum iterations.
    pub max_iterations: usize,
    /// Stop when the gradient's max-norm falls below this.
    pub gradient_tolerance: f64,
    /// Stop when the relative decrease of the value falls below this.
    pub value_tolerance: f64,
    /// Largest step length (in the variables' units) of the first trial.
    pub max_step: f64,
}

impl Default for LbfgsParams {
    fn default() -> Self {
        LbfgsParams {
            memory: 7,
            max_iterations: 200,
            gradient_tolerance: 1e-6,
            value_tolerance: 1e-9,
            max_step: 0.25,
        }
    }
}

/// What an L-BFGS run did.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LbfgsInfo {
    /// Iterations taken.
    pub iterations: usize,
    /// The caller's stop test ended the run.
    pub stopped: bool,
}

/// Minimises `f` from `x` in place; `f(x, grad)` returns the value and fills `grad`.
#[cfg(test)]
pub(crate) fn minimize(
    x: &mut [f64],
    params: &LbfgsParams,
    f: impl FnMut(&[f64], &mut [f64]) -> f64,
) -> LbfgsInfo {
    minimize_until(x, params, f, || false)
}

/// As [`minimize`], but `stop()` is asked after each accepted step (whose
/// point was the last one `f` evaluated) and ends the run when it says so.
pub(crate) fn minimize_until(
    x: &mut [f64],
    params: &LbfgsParams,
    mut f: impl FnMut(&[f64], &mut [f64]) -> f64,
    mut stop: impl FnMut() -> bool,
) -> LbfgsInfo {
    let n = x.len();
    let mut g = vec![0.0; n];
    let mut value = f(x, &mut g);
    if n == 0 || !value.is_finite() {
        return LbfgsInfo { iterations: 0, stopped: false };
    }
    let m = params.memory.max(1);
    // Ring buffers of the correction pairs: slot (head + i) % m is the i-th oldest.
    let mut s_hist = vec![0.0; m * n];
    let mut y_hist = vec![0.0; m * n];
    let mut rho = vec![0.0; m];
    let (mut head, mut len) = (0usize, 0usize);
    let mut alpha = vec![0.0; m];
    let mut d = vec![0.0; n];
    let mut x_new = vec![0.0; n];
    let mut g_new = vec![0.0; n];
    let mut iterations = 0;
    while iterations < params.max_iterations {
        if max_abs(&g) < params.gradient_tolerance {
            break;
        }
        iterations += 1;
        // Two-loop recursion: d = -H g.
        d.copy_from_slice(&g);
        let slot = |i: usize| ((head + i) % m) * n..((head + i) % m) * n + n;
        for i in (0..len).rev() {
            alpha[i] = rho[(head + i) % m] * dot(&s_hist[slot(i)], &d);
            axpy(-alpha[i], &y_hist[slot(i)], &mut d);
        }
        if len > 0 {
            let (sl, yl) = (&s_hist[slot(len - 1)], &y_hist[slot(len - 1)]);
            let gamma = dot(sl, yl) / dot(yl, yl);
            d.iter_mut().for_each(|v| *v *= gamma);
        }
        for i in 0..len {
            let beta = rho[(head + i) % m] * dot(&y_hist[slot(i)], &d);
            axpy(alpha[i] - beta, &s_hist[slot(i)], &mut d);
        }
        d.iter_mut().for_each(|v| *v = -*v);
        let mut slope = dot(&g, &d);
        if slope >= 0.0 || !slope.is_finite() {
            // Not a descent direction: restart from steepest descent.
            len = 0;
            d.iter_mut().zip(&g).for_each(|(v, gi)| *v = -gi);
            slope = dot(&g, &d);
        }
        let mut step = 1.0;
        let dmax = max_abs(&d);
        if dmax * step > params.max_step {
            step = params.max_step / dmax;
        }
        let mut accepted = false;
        for _ in 0..40 {
            for i in 0..n {
                x_new[i] = x[i] + step * d[i];
            }
            let v = f(&x_new, &mut g_new);
            if v.is_finite() && v <= value + 1e-4 * step * slope {
                accepted = true;
                let decrease = value - v;
                // Update the history (overwrite the oldest pair when full).
                let (mut sy, mut yy) = (0.0, 0.0);
                for i in 0..n {
                    let (si, yi) = (x_new[i] - x[i], g_new[i] - g[i]);
                    sy += si * yi;
                    yy += yi * yi;
                }
                if sy > 1e-12 * yy.max(f64::MIN_POSITIVE) {
                    let k = if len == m {
                        head = (head + 1) % m;
                        (head + m - 1) % m
                    } else {
                        len += 1;
                        (head + len - 1) % m
                    };
                    for i in 0..n {
                        s_hist[k * n + i] = x_new[i] - x[i];
                        y_hist[k * n + i] = g_new[i] - g[i];
                    }
                    rho[k] = 1.0 / sy;
                }
                x.copy_from_slice(&x_new);
                g.copy_from_slice(&g_new);
                let old = value;
                value = v;
                if stop() {
                    return LbfgsInfo { iterations, stopped: true };
                }
                if decrease <= params.value_tolerance * old.abs().max(1e-300) {
                    return LbfgsInfo { iterations, stopped: false };
                }
                break;
            }
            step *= 0.5;
        }
        if !accepted {
            break;
        }
    }
    LbfgsInfo { iterations, stopped: false }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
    y.iter_mut().zip(x).for_each(|(yi, xi)| *yi += a * xi);
}

fn max_abs(a: &[f64]) -> f64 {
    a.iter().fold(0.0, |m, v| m.max(v.abs()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimises_the_rosenbrock_function() {
        let mut x = vec![-1.2, 1.0];
        let params =
            LbfgsParams { max_iterations: 500, max_step: 1.0, value_tolerance: 0.0, ..Default::default() };
        let info = minimize(&mut x, &params, |x, g| {
            let (a, b) = (x[0], x[1]);
            g[0] = -2.0 * (1.0 - a) - 400.0 * a * (b - a * a);
            g[1] = 200.0 * (b - a * a);
            (1.0 - a).powi(2) + 100.0 * (b - a * a).powi(2)
        });
        assert!((x[0] - 1.0).abs() < 1e-4 && (x[1] - 1.0).abs() < 1e-4, "{x:?} after {info:?}");
    }

    #[test]
    fn rejects_steps_into_infinite_values() {
        // Minimum of x + 1/x on x > 0 is at 1; the function is infinite for x <= 0.
        let mut x = vec![3.0];
        let params = LbfgsParams { max_step: 10.0, ..Default::default() };
        minimize(&mut x, &params, |x, g| {
            if x[0] <= 0.0 {
                return f64::INFINITY;
            }
            g[0] = 1.0 - 1.0 / (x[0] * x[0]);
            x[0] + 1.0 / x[0]
        });
        assert!((x[0] - 1.0).abs() < 1e-5, "{x:?}");
    }
}
