//! A projected Levenberg–Marquardt solver for box-constrained robust least squares:
//!
//! ```text
//! minimise  sum_k rho(|r_k(x)|)  +  lambda/2 |x - x_ref|^2     subject to  lo <= x <= hi
//! ```
//!
//! where each `r_k` is a 3-vector residual with a Jacobian, `rho` is the Huber loss with
//! threshold `delta` (quadratic below it, linear above: robust to outlier keypoints), handled by
//! iteratively reweighted least squares. Each iteration builds the Gauss–Newton normal
//! equations, fixes the variables whose bound is active (at a bound with the gradient pushing
//! outwards), solves the damped system for the free ones by Cholesky, and projects the step
//! back into the box. The damping `mu` shrinks after a step that lowers the cost and grows after
//! one that does not (then the step is retried).

/// The problem the solver sees: residuals (and optionally their Jacobian) at a point.
pub trait Residuals {
    /// Number of variables.
    fn dim(&self) -> usize;
    /// Number of 3-vector residual terms.
    fn terms(&self) -> usize;
    /// Writes the residuals (3 per term) into `r` and, when given, the Jacobian (row-major,
    /// `3 * terms` rows by `dim` columns) into `jac`.
    fn eval(&mut self, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>);
}

/// Solver settings.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SolverConfig {
    /// Huber threshold on a term's residual norm (metres, after weighting); `f64::INFINITY`
    /// for plain least squares.
    pub huber_delta: f64,
    /// Weight of the pull toward the reference point (previous solution), per variable.
    pub regularization: f64,
    /// Iteration cap.
    pub max_iterations: usize,
    /// Converged when the infinity norm of the projected gradient is below this.
    pub gradient_tolerance: f64,
    /// Converged when an accepted step changes no variable by more than this.
    pub step_tolerance: f64,
    /// Converged when an accepted step lowers the cost by less than this fraction.
    pub cost_tolerance: f64,
    /// Initial Levenberg–Marquardt damping (relative to the diagonal).
    pub initial_damping: f64,
}

impl Default for SolverConfig {
    fn default() -> Self {
        SolverConfig {
            huber_delta: 0.02,
            regularization: 1e-6,
            max_iterations: 50,
            gradient_tolerance: 1e-8,
            step_tolerance: 1e-4,
            cost_tolerance: 1e-5,
            initial_damping: 1e-3,
        }
    }
}

/// Why the solver stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Termination {
    /// A convergence test was met: the projected gradient, the model's predicted decrease,
    /// or an accepted step's size or decrease fell below its tolerance.
    Converged,
    /// No step was accepted in the last iteration: every damped trial raised the cost although
    /// the model predicted a decrease (a minimum only up to the problem's nonlinearity or
    /// noise, or a Jacobian that does not fit the residuals).
    Stalled,
    /// `max_iterations` were taken without meeting a test.
    IterationCap,
}

/// What the solver did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveReport {
    /// Final objective value (robust residual cost plus regulariser).
    pub cost: f64,
    /// Gauss–Newton iterations taken.
    pub iterations: usize,
    pub termination: Termination,
}

impl SolveReport {
    /// Whether a convergence test was met (not stalled, not capped).
    pub fn converged(&self) -> bool {
        self.termination == Termination::Converged
    }
}

/// Reusable buffers, so that solving allocates nothing once warmed up.
#[derive(Debug, Default, Clone)]
pub struct Workspace {
    r: Vec<f64>,
    r_new: Vec<f64>,
    jac: Vec<f64>,
    jac_new: Vec<f64>,
    weights: Vec<f64>,
    h: Vec<f64>,
    g: Vec<f64>,
    free: Vec<usize>,
    nonzero: Vec<usize>,
    envelope: Vec<usize>,
    a: Vec<f64>,
    b: Vec<f64>,
    x_new: Vec<f64>,
}

fn huber(norm: f64, delta: f64) -> f64 {
    if norm <= delta {
        0.5 * norm * norm
    } else {
        delta * (norm - 0.5 * delta)
    }
}

fn cost_of(r: &[f64], x: &[f64], x_ref: &[f64], cfg: &SolverConfig) -> f64 {
    let robust: f64 = r
        .chunks_exact(3)
        .map(|t| {
            huber(
                (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt(),
                cfg.huber_delta,
            )
        })
        .sum();
    let reg: f64 = x.iter().zip(x_ref).map(|(a, b)| (a - b) * (a - b)).sum();
    robust + 0.5 * cfg.regularization * reg
}

/// Cholesky factorisation and solve of the `n x n` symmetric positive definite row-major
/// matrix `a` with right-hand side `b` (both overwritten). Returns false if `a` is not
/// positive definite. Works on the matrix's envelope: `first[i]` is the first nonzero column
/// of row `i` (below the diagonal), and the factor has the same envelope, so a block-diagonal
/// system (fingers that do not interact) costs only its blocks.
fn cholesky_solve(a: &mut [f64], b: &mut [f64], n: usize, first: &mut Vec<usize>) -> bool {
    first.clear();
    first.extend((0..n).map(|i| (0..i).find(|&k| a[i * n + k] != 0.0).unwrap_or(i)));
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in first[j]..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if d <= 0.0 || !d.is_finite() {
            return false;
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in (j + 1)..n {
            if first[i] > j {
                continue;
            }
            let mut s = a[i * n + j];
            for k in first[i].max(first[j])..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
    }
    for i in 0..n {
        let mut s = b[i];
        for k in first[i]..i {
            s -= a[i * n + k] * b[k];
        }
        b[i] = s / a[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in (i + 1)..n {
            if first[k] <= i {
                s -= a[k * n + i] * b[k];
            }
        }
        b[i] = s / a[i * n + i];
    }
    true
}

/// Decrease of the Gauss-Newton model `g.d + d.H.d/2` for the step `d = x_new - x`.
fn predicted_decrease(ws: &Workspace, x: &[f64], n: usize) -> f64 {
    let mut predicted = 0.0;
    for &i in &ws.free {
        let di = ws.x_new[i] - x[i];
        if di == 0.0 {
            continue;
        }
        let mut hd = 0.0;
        for &k in &ws.free {
            hd += ws.h[i * n + k] * (ws.x_new[k] - x[k]);
        }
        predicted -= ws.g[i] * di + 0.5 * di * hd;
    }
    predicted
}

/// Minimises the problem from `x` (updated in place, first clamped into the box).
pub fn solve<P: Residuals>(
    problem: &mut P,
    x: &mut [f64],
    x_ref: &[f64],
    lo: &[f64],
    hi: &[f64],
    cfg: &SolverConfig,
    ws: &mut Workspace,
) -> SolveReport {
    let n = problem.dim();
    let m = 3 * problem.terms();
    ws.r.resize(m, 0.0);
    ws.r_new.resize(m, 0.0);
    ws.jac.resize(m * n, 0.0);
    ws.jac_new.resize(m * n, 0.0);
    ws.weights.resize(m / 3, 1.0);
    ws.h.resize(n * n, 0.0);
    ws.g.resize(n, 0.0);
    ws.x_new.resize(n, 0.0);
    for i in 0..n {
        x[i] = x[i].clamp(lo[i], hi[i]);
    }
    problem.eval(x, &mut ws.r, Some(&mut ws.jac));
    let mut cost = cost_of(&ws.r, x, x_ref, cfg);
    let mut mu = cfg.initial_damping;
    let mut iterations = 0;
    let mut converged = false;
    let mut stalled = false;
    while iterations < cfg.max_iterations {
        iterations += 1;
        // IRLS weights for the Huber loss.
        for (t, w) in ws.r.chunks_exact(3).zip(ws.weights.iter_mut()) {
            let norm = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
            *w = if norm <= cfg.huber_delta {
                1.0
            } else {
                cfg.huber_delta / norm
            };
        }
        // Normal equations H = J^T W J + lambda I, g = J^T W r + lambda (x - x_ref).
        ws.h.iter_mut().for_each(|v| *v = 0.0);
        for i in 0..n {
            ws.g[i] = cfg.regularization * (x[i] - x_ref[i]);
        }
        for row in 0..m {
            let w = ws.weights[row / 3];
            let jr = &ws.jac[row * n..(row + 1) * n];
            // Rows are sparse (a term moves only the joints of one or two fingers).
            ws.nonzero.clear();
            ws.nonzero.extend((0..n).filter(|&i| jr[i] != 0.0));
            let rw = w * ws.r[row];
            for (a, &i) in ws.nonzero.iter().enumerate() {
                let ji = jr[i];
                ws.g[i] += ji * rw;
                let wji = w * ji;
                for &k in &ws.nonzero[a..] {
                    ws.h[i * n + k] += wji * jr[k];
                }
            }
        }
        for i in 0..n {
            ws.h[i * n + i] += cfg.regularization;
            for k in 0..i {
                ws.h[i * n + k] = ws.h[k * n + i];
            }
        }
        // Active bounds: at a bound with the descent direction pointing outside.
        ws.free.clear();
        let mut grad_norm = 0.0f64;
        for i in 0..n {
            let at_lo = x[i] <= lo[i] && ws.g[i] > 0.0;
            let at_hi = x[i] >= hi[i] && ws.g[i] < 0.0;
            if !(at_lo || at_hi) {
                ws.free.push(i);
                grad_norm = grad_norm.max(ws.g[i].abs());
            }
        }
        if grad_norm < cfg.gradient_tolerance || ws.free.is_empty() {
            converged = true;
            break;
        }
        let mut accepted = false;
        for _ in 0..8 {
            // Solve on the free set; a free variable sitting on a bound whose step points out
            // of the box joins the active set and the system is solved again.
            let mut solved;
            loop {
                let nf = ws.free.len();
                ws.a.resize(nf * nf, 0.0);
                ws.b.resize(nf, 0.0);
                for (a_i, &i) in ws.free.iter().enumerate() {
                    for (a_k, &k) in ws.free.iter().enumerate() {
                        ws.a[a_i * nf + a_k] = ws.h[i * n + k];
                    }
                    ws.a[a_i * nf + a_i] += mu * ws.h[i * n + i].max(1e-12);
                    ws.b[a_i] = -ws.g[i];
                }
                solved = cholesky_solve(&mut ws.a, &mut ws.b, nf, &mut ws.envelope);
                if !solved {
                    break;
                }
                let before = ws.free.len();
                let (b, free) = (&ws.b, &mut ws.free);
                let mut a_i = 0;
                free.retain(|&i| {
                    let d = b[a_i];
                    a_i += 1;
                    !((x[i] <= lo[i] && d < 0.0) || (x[i] >= hi[i] && d > 0.0))
                });
                if ws.free.len() == before || ws.free.is_empty() {
                    break;
                }
            }
            if !solved {
                mu *= 10.0;
                continue;
            }
            if ws.free.is_empty() {
                // Every variable is held at a bound: a constrained minimum.
                converged = true;
                break;
            }
            // The projected step (clamped into the box); if clamping spoils it (the model
            // predicts no decrease, as when coupled joints compensated for one that hits its
            // bound), the step is instead shortened to the first bound it meets.
            ws.x_new.copy_from_slice(x);
            for (a_i, &i) in ws.free.iter().enumerate() {
                ws.x_new[i] = (x[i] + ws.b[a_i]).clamp(lo[i], hi[i]);
            }
            let mut predicted = predicted_decrease(ws, x, n);
            if predicted <= 0.0 {
                let mut alpha = 1.0f64;
                for (a_i, &i) in ws.free.iter().enumerate() {
                    let d = ws.b[a_i];
                    if d > 0.0 && x[i] + d > hi[i] {
                        alpha = alpha.min((hi[i] - x[i]) / d);
                    } else if d < 0.0 && x[i] + d < lo[i] {
                        alpha = alpha.min((lo[i] - x[i]) / d);
                    }
                }
                for (a_i, &i) in ws.free.iter().enumerate() {
                    ws.x_new[i] = (x[i] + alpha * ws.b[a_i]).clamp(lo[i], hi[i]);
                }
                predicted = predicted_decrease(ws, x, n);
            }
            // When even the model sees no worthwhile decrease, this is a minimum to the
            // requested precision.
            if predicted <= cfg.cost_tolerance * cost {
                converged = true;
                break;
            }
            // The trial's Jacobian is computed with its residuals and kept if the step is taken.
            problem.eval(&ws.x_new, &mut ws.r_new, Some(&mut ws.jac_new));
            let new_cost = cost_of(&ws.r_new, &ws.x_new, x_ref, cfg);
            if new_cost < cost {
                let step = x
                    .iter()
                    .zip(&ws.x_new)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                let decrease = cost - new_cost;
                x.copy_from_slice(&ws.x_new);
                std::mem::swap(&mut ws.r, &mut ws.r_new);
                std::mem::swap(&mut ws.jac, &mut ws.jac_new);
                cost = new_cost;
                mu = (mu / 3.0).max(1e-12);
                accepted = true;
                if step < cfg.step_tolerance || decrease < cfg.cost_tolerance * cost.max(1e-12) {
                    converged = true;
                }
                break;
            }
            // Rejected. If the model expected little anyway, the nonlinearity is at the noise
            // level of what is left: stop here rather than shrink the step again and again.
            if predicted <= 100.0 * cfg.cost_tolerance * cost {
                break;
            }
            mu *= 4.0;
        }
        if !accepted && !converged {
            // No damped step lowers the cost: stop, and say so.
            stalled = true;
        }
        if converged || stalled {
            break;
        }
    }
    SolveReport {
        cost,
        iterations,
        termination: if converged {
            Termination::Converged
        } else if stalled {
            Termination::Stalled
        } else {
            Termination::IterationCap
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// r(x) = (x0 - 1, x1 + 2, x0 * x1): a small nonlinear least-squares problem.
    struct Toy;
    impl Residuals for Toy {
        fn dim(&self) -> usize {
            2
        }
        fn terms(&self) -> usize {
            1
        }
        fn eval(&mut self, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
            r[0] = x[0] - 1.0;
            r[1] = x[1] + 2.0;
            r[2] = 0.1 * x[0] * x[1];
            if let Some(j) = jac {
                j.copy_from_slice(&[1.0, 0.0, 0.0, 1.0, 0.1 * x[1], 0.1 * x[0]]);
            }
        }
    }

    fn cfg() -> SolverConfig {
        SolverConfig {
            huber_delta: f64::INFINITY,
            regularization: 0.0,
            gradient_tolerance: 1e-12,
            step_tolerance: 1e-12,
            cost_tolerance: 1e-14,
            ..Default::default()
        }
    }

    #[test]
    fn unconstrained_minimum_matches_the_stationarity_condition() {
        let mut x = vec![0.0, 0.0];
        let rep = solve(
            &mut Toy,
            &mut x,
            &[0.0, 0.0],
            &[-10.0; 2],
            &[10.0; 2],
            &cfg(),
            &mut Workspace::default(),
        );
        assert_eq!(rep.termination, Termination::Converged);
        // Gradient of 0.5|r|^2 vanishes at the solution.
        let (a, b) = (x[0], x[1]);
        let g0 = (a - 1.0) + 0.01 * a * b * b;
        let g1 = (b + 2.0) + 0.01 * b * a * a;
        assert!(g0.abs() < 1e-6 && g1.abs() < 1e-6, "{x:?}");
    }

    /// r(x) = x - 1 with a Jacobian of the wrong sign: every model step goes uphill.
    struct WrongJacobian;
    impl Residuals for WrongJacobian {
        fn dim(&self) -> usize {
            1
        }
        fn terms(&self) -> usize {
            1
        }
        fn eval(&mut self, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>) {
            r.copy_from_slice(&[x[0] - 1.0, 0.0, 0.0]);
            if let Some(j) = jac {
                j.copy_from_slice(&[-1.0, 0.0, 0.0]);
            }
        }
    }

    #[test]
    fn a_solve_without_an_accepted_step_is_stalled_and_a_capped_one_says_so() {
        let mut x = vec![0.0];
        let rep = solve(
            &mut WrongJacobian,
            &mut x,
            &[0.0],
            &[-10.0],
            &[10.0],
            &cfg(),
            &mut Workspace::default(),
        );
        assert_eq!(rep.termination, Termination::Stalled, "{rep:?}");
        assert!(!rep.converged());
        assert_eq!(x, vec![0.0], "no step was taken");
        // One iteration on a problem that needs several.
        let mut x = vec![0.0, 0.0];
        let capped = SolverConfig {
            max_iterations: 1,
            ..cfg()
        };
        let rep = solve(
            &mut Toy,
            &mut x,
            &[0.0, 0.0],
            &[-10.0; 2],
            &[10.0; 2],
            &capped,
            &mut Workspace::default(),
        );
        assert_eq!(rep.termination, Termination::IterationCap, "{rep:?}");
        assert_eq!(rep.iterations, 1);
    }

    #[test]
    fn active_bounds_are_respected_and_the_rest_optimised() {
        let mut x = vec![0.0, 0.0];
        let rep = solve(
            &mut Toy,
            &mut x,
            &[0.0, 0.0],
            &[-10.0, -1.0],
            &[0.5, 10.0],
            &cfg(),
            &mut Workspace::default(),
        );
        assert_eq!(rep.termination, Termination::Converged);
        assert_eq!(x[0], 0.5, "upper bound active");
        assert_eq!(x[1], -1.0, "lower bound active");
    }

    #[test]
    fn cholesky_solves_a_known_system() {
        let mut a = vec![4.0, 2.0, 2.0, 3.0];
        let mut b = vec![2.0, 1.0];
        assert!(cholesky_solve(&mut a, &mut b, 2, &mut Vec::new()));
        assert!((b[0] - 0.5).abs() < 1e-12 && b[1].abs() < 1e-12);
        let mut bad = vec![1.0, 2.0, 2.0, 1.0];
        assert!(!cholesky_solve(
            &mut bad,
            &mut [0.0, 0.0],
            2,
            &mut Vec::new()
        ));
        // Block-diagonal with a coupled tail: [[2,0,0],[0,3,1],[0,1,4]] x = [2, 5, 9].
        let mut a3 = vec![2.0, 0.0, 0.0, 0.0, 3.0, 1.0, 0.0, 1.0, 4.0];
        let mut b3 = vec![2.0, 5.0, 9.0];
        assert!(cholesky_solve(&mut a3, &mut b3, 3, &mut Vec::new()));
        let x = [1.0, 1.0, 2.0];
        for (u, v) in b3.iter().zip(x) {
            assert!((u - v).abs() < 1e-12, "{b3:?}");
        }
    }
}
