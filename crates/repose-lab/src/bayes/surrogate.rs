//! A Gaussian-process surrogate of one target's mean response, with the run-to-run scatter
//! fitted as a noise variance.
//!
//! # The model
//!
//! Parameters scaled to u ∈ [0, 1]^d, responses standardised (z = (y − ȳ)/s_y). Then
//! (Rasmussen & Williams 2006, *Gaussian Processes for Machine Learning*, ch. 2 and 5;
//! Santner, Williams & Notz 2003, *The Design and Analysis of Computer Experiments*, §3.3):
//!
//! ```text
//! z_i = β + f(u_i) + ε_i,   f ~ GP(0, σ² k),   ε_i ~ N(0, σ² λ) independent,
//! k(u, u') = exp(−½ Σ_j (u_j − u'_j)² / ℓ_j²)          (squared exponential, one ℓ per parameter)
//! ```
//!
//! λ = σ_ε²/σ² is the noise-to-signal ratio: the run-to-run scatter of the simulation (the
//! "nugget"), fitted with the length-scales ℓ_j rather than fixed, so replicate runs, or close
//! runs that disagree, are read as scatter and not interpolated. With C = R + λI (R_ik =
//! k(u_i, u_k)), the constant β and σ² have closed-form maximum-likelihood values given (ℓ, λ)
//! (generalised least squares, 1 = the vector of ones):
//!
//! ```text
//! β̂ = 1ᵀC⁻¹z / 1ᵀC⁻¹1,   σ̂² = (z − β̂1)ᵀ C⁻¹ (z − β̂1) / n,
//! −2 log L(ℓ, λ) = n log σ̂² + log det C   (+ constants)
//! ```
//!
//! and (ℓ, λ) minimise that, plus a weak log-normal prior on each ℓ (median 0.5, log-SD 1.5) that
//! keeps a handful of points from fitting a wiggle to noise (a maximum a posteriori fit; the
//! prior is the kind Gelman et al. 2013, *Bayesian Data Analysis*, ch. 21, recommend). The
//! minimisation is Nelder–Mead in (log ℓ, log λ) within bounds, from several starts.
//!
//! The predicted mean response at u, and the variance of that prediction (of the *mean*
//! response, not of one run: the noise is left out), with r = (k(u, u_i))ᵢ, the universal-kriging
//! form that includes the uncertainty of β̂ (Santner et al. eq. 3.3.6):
//!
//! ```text
//! μ(u) = β̂ + rᵀ C⁻¹ (z − β̂1)
//! v(u) = σ̂² [1 − rᵀC⁻¹r + (1 − 1ᵀC⁻¹r)² / 1ᵀC⁻¹1]
//! ```
//!
//! The run-to-run scatter of one run is σ̂² λ (× s_y² in the response's unit).
//!
//! # Why not egobox-gp
//!
//! egobox-gp (0.37) fits the length-scales of a Kriging model, but its `GaussianProcess` takes the
//! nugget as a fixed regularisation, so the DEM scatter (about 1° for the funnel angle) would
//! have to be known beforehand; the calibration needs it fitted, from repeats or from close
//! points that disagree. It also works through ndarray 0.16 and linfa 0.8, about thirty crates
//! for what is here a Cholesky factorisation of at most a few hundred points; the posterior's
//! sampler calls the predictor some 10⁵ times a round, one point at a time, which this plain
//! `Vec<f64>` code does without allocating a matrix per call.

use super::BayesError;

/// Bounds of a length-scale ℓ_j, in units of the parameter's range [-].
pub const LENGTH_SCALE_BOUNDS: (f64, f64) = (0.03, 30.0);
/// Bounds of the noise-to-signal ratio λ [-].
pub const NOISE_RATIO_BOUNDS: (f64, f64) = (1e-6, 10.0);

/// A fitted Gaussian process over [0, 1]^d.
#[derive(Debug, Clone)]
pub struct GaussianProcess {
    /// Training inputs, scaled to [0, 1]^d
    points: Vec<Vec<f64>>,
    /// Length-scales ℓ_j [-]
    pub length_scales: Vec<f64>,
    /// Noise-to-signal ratio λ [-]
    pub noise_ratio: f64,
    /// σ̂² in standardised units [-]
    process_variance: f64,
    /// β̂ in standardised units [-]
    constant: f64,
    /// Response centre ȳ and scale s_y [unit of the response]
    centre: f64,
    scale: f64,
    /// Lower Cholesky factor of C, row-major n×n
    cholesky: Vec<f64>,
    /// C⁻¹ (z − β̂1)
    alpha: Vec<f64>,
    /// L⁻¹ 1
    ones_whitened: Vec<f64>,
    /// 1ᵀ C⁻¹ 1
    ones_precision: f64,
    /// −2 log L + penalty at the fit
    pub objective: f64,
}

/// Starting hyperparameters for the fit (log ℓ_j…, log λ); the previous fit's are a good start.
pub type Hyperparameters = Vec<f64>;

impl GaussianProcess {
    /// Fits the process to responses `y` [unit of the response] at `points` (in [0, 1]^d),
    /// starting also from `start` when given.
    ///
    /// Errors: fewer than 3 points, non-finite values, or no factorisable fit.
    pub fn fit(
        points: &[Vec<f64>],
        y: &[f64],
        start: Option<&Hyperparameters>,
    ) -> Result<GaussianProcess, BayesError> {
        Self::fit_until(points, y, start, &|| false)
    }

    /// [`Self::fit`], asking `stop` between the steps of the minimisation: once it says yes, the
    /// fit ends with [`BayesError::Stopped`].
    pub fn fit_until(
        points: &[Vec<f64>],
        y: &[f64],
        start: Option<&Hyperparameters>,
        stop: &dyn Fn() -> bool,
    ) -> Result<GaussianProcess, BayesError> {
        let n = points.len();
        if n < 3 || y.len() != n {
            return Err(BayesError::Surrogate(format!(
                "{n} point(s) with a response; a surrogate needs at least 3"
            )));
        }
        if y.iter().any(|v| !v.is_finite()) {
            return Err(BayesError::Surrogate("a response is not finite".into()));
        }
        let d = points[0].len();
        let centre = y.iter().sum::<f64>() / n as f64;
        let var = y.iter().map(|v| (v - centre).powi(2)).sum::<f64>() / (n as f64 - 1.0);
        let scale = if var > 0.0 { var.sqrt() } else { 1.0 };
        let z: Vec<f64> = y.iter().map(|v| (v - centre) / scale).collect();

        let lo: Vec<f64> = (0..=d)
            .map(|j| {
                if j < d {
                    LENGTH_SCALE_BOUNDS.0.ln()
                } else {
                    NOISE_RATIO_BOUNDS.0.ln()
                }
            })
            .collect();
        let hi: Vec<f64> = (0..=d)
            .map(|j| {
                if j < d {
                    LENGTH_SCALE_BOUNDS.1.ln()
                } else {
                    NOISE_RATIO_BOUNDS.1.ln()
                }
            })
            .collect();
        let objective = |psi: &[f64]| -> f64 {
            let psi: Vec<f64> = psi
                .iter()
                .zip(lo.iter().zip(&hi))
                .map(|(p, (l, h))| p.clamp(*l, *h))
                .collect();
            match concentrated(points, &z, &psi) {
                Some(c) => c.objective,
                None => f64::INFINITY,
            }
        };
        let mut starts: Vec<Vec<f64>> = vec![
            [vec![0.3f64.ln(); d], vec![0.05f64.ln()]].concat(),
            [vec![1.0f64.ln(); d], vec![0.3f64.ln()]].concat(),
            [vec![0.15f64.ln(); d], vec![0.01f64.ln()]].concat(),
        ];
        if let Some(s) = start
            && s.len() == d + 1
        {
            starts.insert(0, s.clone());
        }
        let mut best: Option<(Vec<f64>, f64)> = None;
        for s in &starts {
            let (x, f) = nelder_mead(&objective, s, 0.7, 60 * (d + 1) + 80, stop);
            if stop() {
                return Err(BayesError::Stopped);
            }
            if f.is_finite() && best.as_ref().is_none_or(|b| f < b.1) {
                best = Some((x, f));
            }
        }
        let (psi, _) = best.ok_or_else(|| {
            BayesError::Surrogate("no length-scales and scatter give a usable fit".into())
        })?;
        let psi: Vec<f64> = psi
            .iter()
            .zip(lo.iter().zip(&hi))
            .map(|(p, (l, h))| p.clamp(*l, *h))
            .collect();
        let c = concentrated(points, &z, &psi)
            .ok_or_else(|| BayesError::Surrogate("the fitted covariance is singular".into()))?;
        Ok(GaussianProcess {
            points: points.to_vec(),
            length_scales: psi[..d].iter().map(|v| v.exp()).collect(),
            noise_ratio: psi[d].exp(),
            process_variance: c.sigma2,
            constant: c.beta,
            centre,
            scale,
            cholesky: c.cholesky,
            alpha: c.alpha,
            ones_whitened: c.ones_whitened,
            ones_precision: c.ones_precision,
            objective: c.objective,
        })
    }

    /// The fitted hyperparameters (log ℓ_j…, log λ), to start the next fit from.
    pub fn hyperparameters(&self) -> Hyperparameters {
        self.length_scales
            .iter()
            .map(|l| l.ln())
            .chain(std::iter::once(self.noise_ratio.ln()))
            .collect()
    }

    /// Number of training points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether it has no training points (never, once fitted).
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The SD of one run about the mean response, σ̂ √λ [unit of the response].
    pub fn scatter_sd(&self) -> f64 {
        (self.process_variance * self.noise_ratio).sqrt() * self.scale
    }

    /// The variance of one run about the mean response [unit of the response²].
    pub fn noise_variance(&self) -> f64 {
        self.process_variance * self.noise_ratio * self.scale * self.scale
    }

    /// The correlations r = (k(u, u_i))ᵢ.
    fn correlations(&self, u: &[f64], out: &mut [f64]) {
        for (o, p) in out.iter_mut().zip(&self.points) {
            *o = kernel(u, p, &self.length_scales);
        }
    }

    /// L⁻¹ r for the correlations of `u`: what the covariance between predictions needs.
    pub fn whitened(&self, u: &[f64]) -> Vec<f64> {
        let mut r = vec![0.0; self.points.len()];
        self.correlations(u, &mut r);
        forward_solve(&self.cholesky, &mut r);
        r
    }

    /// The predicted mean response at `u` and the variance of that prediction [unit of the
    /// response, its square].
    pub fn predict(&self, u: &[f64]) -> (f64, f64) {
        let n = self.points.len();
        let mut r = vec![0.0; n];
        self.correlations(u, &mut r);
        let mean: f64 = self.constant + r.iter().zip(&self.alpha).map(|(a, b)| a * b).sum::<f64>();
        forward_solve(&self.cholesky, &mut r);
        let (v, w) = self.variance_terms(&r);
        (
            self.centre + self.scale * mean,
            (self.process_variance * (1.0 - v + w)).max(0.0) * self.scale * self.scale,
        )
    }

    fn variance_terms(&self, whitened: &[f64]) -> (f64, f64) {
        let rr: f64 = whitened.iter().map(|a| a * a).sum();
        let one_r: f64 = whitened
            .iter()
            .zip(&self.ones_whitened)
            .map(|(a, b)| a * b)
            .sum();
        (rr, (1.0 - one_r).powi(2) / self.ones_precision)
    }

    /// The covariance of the predicted mean responses at `a` and `b`, from their correlations
    /// and [`whitened`](Self::whitened) vectors [unit of the response²].
    pub fn covariance(&self, a: &[f64], wa: &[f64], b: &[f64], wb: &[f64]) -> f64 {
        let k = kernel(a, b, &self.length_scales);
        let ab: f64 = wa.iter().zip(wb).map(|(x, y)| x * y).sum();
        let oa: f64 = wa.iter().zip(&self.ones_whitened).map(|(x, y)| x * y).sum();
        let ob: f64 = wb.iter().zip(&self.ones_whitened).map(|(x, y)| x * y).sum();
        self.process_variance
            * (k - ab + (1.0 - oa) * (1.0 - ob) / self.ones_precision)
            * self.scale
            * self.scale
    }
}

/// The squared-exponential correlation.
fn kernel(a: &[f64], b: &[f64], length_scales: &[f64]) -> f64 {
    let s: f64 = a
        .iter()
        .zip(b)
        .zip(length_scales)
        .map(|((x, y), l)| ((x - y) / l).powi(2))
        .sum();
    (-0.5 * s).exp()
}

struct Concentrated {
    objective: f64,
    sigma2: f64,
    beta: f64,
    cholesky: Vec<f64>,
    alpha: Vec<f64>,
    ones_whitened: Vec<f64>,
    ones_precision: f64,
}

/// The profile likelihood at (log ℓ, log λ) = `psi`, with β̂ and σ̂² in closed form.
fn concentrated(points: &[Vec<f64>], z: &[f64], psi: &[f64]) -> Option<Concentrated> {
    let n = points.len();
    let d = psi.len() - 1;
    let ls: Vec<f64> = psi[..d].iter().map(|v| v.exp()).collect();
    let lambda = psi[d].exp();
    let mut c = vec![0.0; n * n];
    for i in 0..n {
        for k in 0..=i {
            let v = kernel(&points[i], &points[k], &ls);
            c[i * n + k] = v;
            c[k * n + i] = v;
        }
        // λ, and a jitter for points that coincide.
        c[i * n + i] += lambda + 1e-10;
    }
    let l = cholesky(c, n)?;
    let mut ones = vec![1.0; n];
    forward_solve(&l, &mut ones);
    let mut zw = z.to_vec();
    forward_solve(&l, &mut zw);
    let ones_precision: f64 = ones.iter().map(|a| a * a).sum();
    let beta = ones.iter().zip(&zw).map(|(a, b)| a * b).sum::<f64>() / ones_precision;
    let rw: Vec<f64> = zw.iter().zip(&ones).map(|(a, b)| a - beta * b).collect();
    let sigma2 = (rw.iter().map(|a| a * a).sum::<f64>() / n as f64).max(1e-12);
    let log_det: f64 = (0..n).map(|i| 2.0 * l[i * n + i].ln()).sum();
    // The log-normal prior on each ℓ: median 0.5, log-SD 1.5.
    let prior: f64 = psi[..d]
        .iter()
        .map(|p| ((p - 0.5f64.ln()) / 1.5).powi(2))
        .sum();
    let objective = n as f64 * sigma2.ln() + log_det + prior;
    let mut alpha = rw;
    backward_solve(&l, &mut alpha);
    Some(Concentrated {
        objective,
        sigma2,
        beta,
        cholesky: l,
        alpha,
        ones_whitened: ones,
        ones_precision,
    })
}

/// The lower Cholesky factor of the symmetric positive definite `a` (row-major n×n), or None.
pub(crate) fn cholesky(mut a: Vec<f64>, n: usize) -> Option<Vec<f64>> {
    for j in 0..n {
        let mut s = a[j * n + j];
        for k in 0..j {
            s -= a[j * n + k] * a[j * n + k];
        }
        if s.is_nan() || s <= 0.0 || !s.is_finite() {
            return None;
        }
        let djj = s.sqrt();
        a[j * n + j] = djj;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / djj;
        }
        for k in j + 1..n {
            a[j * n + k] = 0.0;
        }
    }
    Some(a)
}

/// Solves L x = b in place.
pub(crate) fn forward_solve(l: &[f64], b: &mut [f64]) {
    let n = b.len();
    for i in 0..n {
        let mut s = b[i];
        let row = &l[i * n..i * n + i];
        for (k, lv) in row.iter().enumerate() {
            s -= lv * b[k];
        }
        b[i] = s / l[i * n + i];
    }
}

/// Solves Lᵀ x = b in place.
pub(crate) fn backward_solve(l: &[f64], b: &mut [f64]) {
    let n = b.len();
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[k * n + i] * b[k];
        }
        b[i] = s / l[i * n + i];
    }
}

/// Nelder–Mead minimisation (Nelder & Mead 1965, *Comput. J.* 7, 308–313; the standard
/// coefficients 1, 2, ½, ½) from `start` with initial steps `step`, at most `evaluations` calls,
/// and none more once `stop` says so.
/// Written here because the GP fit is its only user and argmin's version works on its own
/// problem traits for what is some forty lines.
pub(crate) fn nelder_mead(
    f: &dyn Fn(&[f64]) -> f64,
    start: &[f64],
    step: f64,
    evaluations: usize,
    stop: &dyn Fn() -> bool,
) -> (Vec<f64>, f64) {
    let d = start.len();
    let mut simplex: Vec<(Vec<f64>, f64)> = Vec::with_capacity(d + 1);
    simplex.push((start.to_vec(), f(start)));
    for j in 0..d {
        let mut x = start.to_vec();
        x[j] += step;
        let v = f(&x);
        simplex.push((x, v));
    }
    let mut used = d + 1;
    let order = |s: &mut Vec<(Vec<f64>, f64)>| {
        s.sort_by(|a, b| a.1.partial_cmp(&b.1).unwrap_or(std::cmp::Ordering::Equal))
    };
    while used < evaluations && !stop() {
        order(&mut simplex);
        let spread = (simplex[d].1 - simplex[0].1).abs();
        if spread.is_finite() && spread < 1e-7 {
            break;
        }
        let centroid: Vec<f64> = (0..d)
            .map(|j| simplex[..d].iter().map(|p| p.0[j]).sum::<f64>() / d as f64)
            .collect();
        let along = |t: f64| -> Vec<f64> {
            centroid
                .iter()
                .zip(&simplex[d].0)
                .map(|(c, w)| c + t * (w - c))
                .collect()
        };
        let reflected = along(-1.0);
        let fr = f(&reflected);
        used += 1;
        if fr < simplex[0].1 {
            let expanded = along(-2.0);
            let fe = f(&expanded);
            used += 1;
            simplex[d] = if fe < fr {
                (expanded, fe)
            } else {
                (reflected, fr)
            };
        } else if fr < simplex[d - 1].1 {
            simplex[d] = (reflected, fr);
        } else {
            let contracted = if fr < simplex[d].1 {
                along(-0.5)
            } else {
                along(0.5)
            };
            let fc = f(&contracted);
            used += 1;
            if fc < fr.min(simplex[d].1) {
                simplex[d] = (contracted, fc);
            } else {
                let best = simplex[0].0.clone();
                for p in simplex.iter_mut().skip(1) {
                    p.0 =
                        p.0.iter()
                            .zip(&best)
                            .map(|(x, b)| b + 0.5 * (x - b))
                            .collect();
                    p.1 = f(&p.0);
                    used += 1;
                }
            }
        }
    }
    order(&mut simplex);
    simplex.swap_remove(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_pcg::Pcg64;

    fn normal(rng: &mut Pcg64) -> f64 {
        super::super::standard_normal(rng)
    }

    #[test]
    fn nelder_mead_finds_the_rosenbrock_minimum() {
        let f = |x: &[f64]| (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2);
        let (x, v) = nelder_mead(&f, &[-1.2, 1.0], 0.5, 2000, &|| false);
        assert!(v < 1e-6 && (x[0] - 1.0).abs() < 1e-2, "{x:?} {v}");
    }

    /// Without noise the fit interpolates a smooth function and predicts it between points.
    #[test]
    fn interpolates_a_smooth_function() {
        let points: Vec<Vec<f64>> = (0..8).map(|i| vec![i as f64 / 7.0]).collect();
        let y: Vec<f64> = points.iter().map(|p| (3.0 * p[0]).sin()).collect();
        let gp = GaussianProcess::fit(&points, &y, None).unwrap();
        for &u in &[0.1, 0.37, 0.66, 0.93] {
            let (m, v) = gp.predict(&[u]);
            assert!((m - (3.0 * u).sin()).abs() < 5e-3, "at {u}: {m}");
            assert!(v.sqrt() < 0.02, "sd {}", v.sqrt());
        }
        assert!(gp.scatter_sd() < 0.01, "scatter {}", gp.scatter_sd());
    }

    /// With run-to-run scatter of SD 1 the fitted scatter is close to 1, and the predictive
    /// interval of the mean holds the true mean response at about the nominal rate.
    #[test]
    fn fits_the_scatter_and_covers_the_mean() {
        let mut covered = 0;
        let mut total = 0;
        let mut scatter = Vec::new();
        for seed in 0..20 {
            let mut rng = Pcg64::seed_from_u64(seed);
            let points: Vec<Vec<f64>> = (0..30)
                .map(|_| vec![rng.random::<f64>(), rng.random::<f64>()])
                .collect();
            let truth = |p: &[f64]| 20.0 + 8.0 * p[0] + 4.0 * (2.0 * p[1]).sin();
            let y: Vec<f64> = points.iter().map(|p| truth(p) + normal(&mut rng)).collect();
            let gp = GaussianProcess::fit(&points, &y, None).unwrap();
            scatter.push(gp.scatter_sd());
            for _ in 0..10 {
                let u = [rng.random::<f64>(), rng.random::<f64>()];
                let (m, v) = gp.predict(&u);
                total += 1;
                if (m - truth(&u)).abs() <= 1.96 * v.sqrt() {
                    covered += 1;
                }
            }
        }
        let mean_scatter = scatter.iter().sum::<f64>() / scatter.len() as f64;
        assert!(
            (0.8..1.2).contains(&mean_scatter),
            "fitted scatter {mean_scatter}"
        );
        let rate = covered as f64 / total as f64;
        assert!(rate > 0.88, "coverage of the mean response {rate}");
    }
}
