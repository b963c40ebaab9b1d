//! The posterior over the parameters, sampled on the surrogates; its summaries, and what the
//! tests identify.
//!
//! # The likelihood
//!
//! For target k with measured mean m_k, the surrogate's predicted mean response μ_k(θ) and that
//! prediction's variance v_k(θ) (the surrogate's own uncertainty, which already carries the
//! run-to-run scatter through the fitted noise; see `surrogate`):
//!
//! - a mean of n measurements with sample SD s: (m_k − μ_k(θ)) / √(s²/n + v_k(θ)) is taken as
//!   Student-t with n − 1 degrees of freedom (the t, not a normal, because s is itself estimated
//!   from n values: Gelman et al. 2013, *Bayesian Data Analysis*, §3.2; the surrogate variance is
//!   added to the scale, an approximation that is exact in the limits of either term alone);
//! - an "about" value m ± t (a tolerance without SD): normal with SD t / 1.96, i.e. the tolerance
//!   is read as the half-width of a 95 % range.
//!
//! The targets are independent tests, so their log-likelihoods add; the prior is uniform over the
//! ranges; a factor for failed runs multiplies it (see `feasibility`).
//!
//! # The sampler
//!
//! Sequential Monte Carlo with adaptive tempering (Del Moral, Doucet & Jasra 2006, *J. R. Stat.
//! Soc. B* 68, 411–436; the adaptive temperatures of Jasra et al. 2011, *Scand. J. Stat.* 38,
//! 1–22): particles drawn from the prior are moved through the tempered posteriors
//! prior × likelihood^β, β from 0 to 1, each step choosing the next β so that the effective sample
//! size of the reweighted particles is half their number, then resampling (systematic) and
//! moving each particle by random-walk Metropolis steps whose proposal covariance is
//! (2.38²/d) × the particles' own (Roberts & Rosenthal 2001, *Stat. Sci.* 16, 351–367). SMC rather
//! than a single Markov chain because a calibration's posterior can have two modes or a long
//! ridge (two parameters that only act together), which one chain crosses slowly and tempering
//! handles; GrainLearning's filter is an SMC of the same family, run on the simulations
//! themselves rather than on a surrogate.

use rand::RngExt;
use rand_pcg::Pcg64;

use super::design::latin_hypercube_until;

/// What the sampler needs: the log-likelihood at a point of [0, 1]^d.
pub type LogLikelihood<'a> = dyn Fn(&[f64]) -> f64 + 'a;

/// Metropolis moves per tempering step.
pub const MOVES: usize = 6;

/// Samples the posterior ∝ 1_{[0,1]^d}(u) · exp(loglik(u)) with `particles` particles; returns
/// equally weighted samples in [0, 1]^d.
pub fn sample(
    loglik: &LogLikelihood<'_>,
    d: usize,
    particles: usize,
    rng: &mut Pcg64,
) -> Vec<Vec<f64>> {
    sample_until(loglik, d, particles, rng, &|| false).unwrap_or_default()
}

/// [`sample`], asking `stop` at every tempering step and Metropolis sweep (and while the first
/// particles are spread): `None` once it says yes. The answer does not change the draws, so a
/// sampler that is not stopped gives [`sample`]'s samples.
pub fn sample_until(
    loglik: &LogLikelihood<'_>,
    d: usize,
    particles: usize,
    rng: &mut Pcg64,
    stop: &dyn Fn() -> bool,
) -> Option<Vec<Vec<f64>>> {
    let n = particles.max(10);
    let mut x = latin_hypercube_until(n, d, rng, stop)?;
    if stop() {
        return None;
    }
    let mut ll: Vec<f64> = x.iter().map(|u| loglik(u)).collect();
    let mut beta = 0.0;
    let mut scale = 2.38 / (d as f64).sqrt();
    let mut steps = 0;
    while beta < 1.0 && steps < 200 {
        steps += 1;
        let ess = |b: f64| -> f64 {
            let db = b - beta;
            let max = ll.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let w: Vec<f64> = ll.iter().map(|l| (db * (l - max)).exp()).collect();
            let s: f64 = w.iter().sum();
            let s2: f64 = w.iter().map(|v| v * v).sum();
            if s2 > 0.0 { s * s / s2 } else { 0.0 }
        };
        let next = if ess(1.0) >= 0.5 * n as f64 {
            1.0
        } else {
            let (mut lo, mut hi) = (beta, 1.0);
            for _ in 0..50 {
                let mid = 0.5 * (lo + hi);
                if ess(mid) >= 0.5 * n as f64 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            lo.max(beta + 1e-6)
        };
        // Reweight and resample (systematic).
        let max = ll.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let w: Vec<f64> = ll
            .iter()
            .map(|l| {
                if l.is_finite() {
                    ((next - beta) * (l - max)).exp()
                } else {
                    0.0
                }
            })
            .collect();
        let idx = systematic(&w, n, rng);
        x = idx.iter().map(|&i| x[i].clone()).collect();
        ll = idx.iter().map(|&i| ll[i]).collect();
        beta = next;
        // Move: random-walk Metropolis with the particles' covariance.
        let chol = proposal(&x, d);
        for _ in 0..MOVES {
            if stop() {
                return None;
            }
            let mut accepted = 0;
            for i in 0..n {
                let z: Vec<f64> = (0..d).map(|_| super::standard_normal(rng)).collect();
                let mut y = x[i].clone();
                for r in 0..d {
                    for c in 0..=r {
                        y[r] += scale * chol[r * d + c] * z[c];
                    }
                }
                if y.iter().any(|v| !(0.0..=1.0).contains(v)) {
                    continue;
                }
                let ly = loglik(&y);
                let a = beta * (ly - ll[i]);
                if a >= 0.0 || rng.random::<f64>() < a.exp() {
                    x[i] = y;
                    ll[i] = ly;
                    accepted += 1;
                }
            }
            let rate = accepted as f64 / n as f64;
            if rate < 0.15 {
                scale *= 0.7;
            } else if rate > 0.45 {
                scale = (scale * 1.3).min(3.0);
            }
        }
    }
    Some(x)
}

/// Systematic resampling: `n` indices drawn in proportion to `weights`.
fn systematic(weights: &[f64], n: usize, rng: &mut Pcg64) -> Vec<usize> {
    let total: f64 = weights.iter().sum();
    if total.is_nan() || total <= 0.0 {
        return (0..n).map(|i| i % weights.len()).collect();
    }
    let start: f64 = rng.random::<f64>() / n as f64;
    let mut out = Vec::with_capacity(n);
    let mut cumulative = weights[0] / total;
    let mut i = 0;
    for k in 0..n {
        let t = start + k as f64 / n as f64;
        while cumulative < t && i + 1 < weights.len() {
            i += 1;
            cumulative += weights[i] / total;
        }
        out.push(i);
    }
    out
}

/// The lower Cholesky factor of the particles' covariance (with a floor, so that collapsed
/// particles still move).
fn proposal(x: &[Vec<f64>], d: usize) -> Vec<f64> {
    let cov = covariance(x, d);
    let mut c = cov.clone();
    for j in 0..d {
        c[j * d + j] = c[j * d + j].max(1e-8) + 1e-10;
    }
    super::surrogate::cholesky(c, d).unwrap_or_else(|| {
        let mut diag = vec![0.0; d * d];
        for j in 0..d {
            diag[j * d + j] = cov[j * d + j].max(1e-8).sqrt();
        }
        diag
    })
}

/// The sample covariance of `x` (row-major d×d).
pub fn covariance(x: &[Vec<f64>], d: usize) -> Vec<f64> {
    let n = x.len().max(2) as f64;
    let mean: Vec<f64> = (0..d)
        .map(|j| x.iter().map(|p| p[j]).sum::<f64>() / x.len().max(1) as f64)
        .collect();
    let mut c = vec![0.0; d * d];
    for p in x {
        for r in 0..d {
            for s in 0..d {
                c[r * d + s] += (p[r] - mean[r]) * (p[s] - mean[s]);
            }
        }
    }
    c.iter_mut().for_each(|v| *v /= n - 1.0);
    c
}

/// The `q`-quantile of `sorted` values (linear interpolation between order statistics).
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let h = q * (sorted.len() - 1) as f64;
    let i = h.floor() as usize;
    let frac = h - i as f64;
    if i + 1 < sorted.len() {
        sorted[i] + frac * (sorted[i + 1] - sorted[i])
    } else {
        sorted[sorted.len() - 1]
    }
}

/// One parameter's posterior.
#[derive(Debug, Clone, PartialEq)]
pub struct Marginal {
    /// Posterior mean [unit of the parameter]
    pub mean: f64,
    /// Posterior median [unit of the parameter]
    pub median: f64,
    /// Posterior SD [unit of the parameter]
    pub sd: f64,
    /// Equal-tailed 95 % credible interval [unit of the parameter]
    pub interval_95: (f64, f64),
    /// The interval's width over the range's [-]: 0.95 for a posterior as flat as the prior
    pub width_ratio: f64,
}

/// How well the tests pin a parameter down.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Identified {
    /// The 95 % interval is under [`WEAK`] of the range
    Yes,
    /// Between [`WEAK`] and [`NOT_IDENTIFIED`] of the range
    Weakly,
    /// At least [`NOT_IDENTIFIED`] of the range: nearly the prior
    No,
}

/// Width ratio from which a parameter is "weakly identified" [-].
pub const WEAK: f64 = 0.4;
/// Width ratio from which a parameter is "not identified" [-]; a flat posterior gives 0.95.
pub const NOT_IDENTIFIED: f64 = 0.75;
/// |correlation| from which a pair is reported as a ridge [-].
pub const RIDGE: f64 = 0.8;

impl Identified {
    /// From the interval's width over the range.
    pub fn of(width_ratio: f64) -> Identified {
        if width_ratio >= NOT_IDENTIFIED {
            Identified::No
        } else if width_ratio >= WEAK {
            Identified::Weakly
        } else {
            Identified::Yes
        }
    }

    /// In words.
    pub fn words(self) -> &'static str {
        match self {
            Identified::Yes => "identified",
            Identified::Weakly => "weakly identified",
            Identified::No => "not identified by these tests",
        }
    }
}

/// A principal axis of the posterior, in units of each parameter's range.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// Unit direction (one component per parameter) [-]
    pub direction: Vec<f64>,
    /// Posterior SD along it [-] (a flat posterior over the range: about 0.29)
    pub sd: f64,
}

/// A ridge: two parameters the tests tie together.
#[derive(Debug, Clone, PartialEq)]
pub struct Ridge {
    /// The two parameters (indices)
    pub pair: (usize, usize),
    /// Their posterior correlation [-]
    pub correlation: f64,
}

/// Summaries of equally weighted samples in [0, 1]^d, reported in the parameters' units.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Per parameter
    pub marginals: Vec<Marginal>,
    /// Correlation matrix, d×d [-]
    pub correlation: Vec<Vec<f64>>,
    /// Principal axes, widest first
    pub axes: Vec<Axis>,
    /// Pairs with |correlation| ≥ [`RIDGE`]
    pub ridges: Vec<Ridge>,
}

/// Summarises `samples` (in [0, 1]^d) for parameters with ranges `ranges` [unit of each].
pub fn summarise(samples: &[Vec<f64>], ranges: &[(f64, f64)]) -> Summary {
    let d = ranges.len();
    let to_si = |j: usize, u: f64| ranges[j].0 + u * (ranges[j].1 - ranges[j].0);
    let marginals: Vec<Marginal> = (0..d)
        .map(|j| {
            let mut v: Vec<f64> = samples.iter().map(|p| p[j]).collect();
            v.sort_by(f64::total_cmp);
            let mean = v.iter().sum::<f64>() / v.len().max(1) as f64;
            let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>()
                / (v.len().max(2) - 1) as f64)
                .sqrt();
            let lo = quantile(&v, 0.025);
            let hi = quantile(&v, 0.975);
            let width = ranges[j].1 - ranges[j].0;
            Marginal {
                mean: to_si(j, mean),
                median: to_si(j, quantile(&v, 0.5)),
                sd: sd * width,
                interval_95: (to_si(j, lo), to_si(j, hi)),
                width_ratio: hi - lo,
            }
        })
        .collect();
    let cov = covariance(samples, d);
    let correlation: Vec<Vec<f64>> = (0..d)
        .map(|r| {
            (0..d)
                .map(|s| {
                    let den = (cov[r * d + r] * cov[s * d + s]).sqrt();
                    if den > 0.0 {
                        cov[r * d + s] / den
                    } else if r == s {
                        1.0
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect();
    let (values, vectors) = symmetric_eigen(&cov, d);
    let mut axes: Vec<Axis> = (0..d)
        .map(|k| Axis {
            direction: (0..d).map(|j| vectors[j * d + k]).collect(),
            sd: values[k].max(0.0).sqrt(),
        })
        .collect();
    axes.sort_by(|a, b| b.sd.total_cmp(&a.sd));
    for a in &mut axes {
        // A sign convention: the largest component positive.
        let big = a
            .direction
            .iter()
            .cloned()
            .max_by(|x, y| x.abs().total_cmp(&y.abs()))
            .unwrap_or(1.0);
        if big < 0.0 {
            a.direction.iter_mut().for_each(|v| *v = -*v);
        }
    }
    let mut ridges = Vec::new();
    for (r, row) in correlation.iter().enumerate() {
        for (s, &rho) in row.iter().enumerate().skip(r + 1) {
            if rho.abs() >= RIDGE {
                ridges.push(Ridge {
                    pair: (r, s),
                    correlation: rho,
                });
            }
        }
    }
    Summary {
        marginals,
        correlation,
        axes,
        ridges,
    }
}

/// Eigenvalues and eigenvectors (columns, row-major d×d) of a symmetric matrix, by cyclic
/// Jacobi rotations (Golub & Van Loan, *Matrix Computations*, 4th ed., §8.5): for the 2×2 to
/// 6×6 covariances here, some twenty lines instead of a linear-algebra crate.
pub fn symmetric_eigen(a: &[f64], d: usize) -> (Vec<f64>, Vec<f64>) {
    let mut m = a.to_vec();
    let mut v = vec![0.0; d * d];
    for i in 0..d {
        v[i * d + i] = 1.0;
    }
    for _ in 0..100 {
        let off: f64 = (0..d)
            .flat_map(|p| (0..d).filter(move |&q| q != p).map(move |q| (p, q)))
            .map(|(p, q)| m[p * d + q].powi(2))
            .sum();
        if off < 1e-30 {
            break;
        }
        for p in 0..d {
            for q in p + 1..d {
                let apq = m[p * d + q];
                if apq.abs() < 1e-300 {
                    continue;
                }
                let theta = (m[q * d + q] - m[p * d + p]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..d {
                    let mkp = m[k * d + p];
                    let mkq = m[k * d + q];
                    m[k * d + p] = c * mkp - s * mkq;
                    m[k * d + q] = s * mkp + c * mkq;
                }
                for k in 0..d {
                    let mpk = m[p * d + k];
                    let mqk = m[q * d + k];
                    m[p * d + k] = c * mpk - s * mqk;
                    m[q * d + k] = s * mpk + c * mqk;
                }
                for k in 0..d {
                    let vkp = v[k * d + p];
                    let vkq = v[k * d + q];
                    v[k * d + p] = c * vkp - s * vkq;
                    v[k * d + q] = s * vkp + c * vkq;
                }
            }
        }
    }
    ((0..d).map(|i| m[i * d + i]).collect(), v)
}

/// In words: which parameters the tests pin down, which they leave open, and which pairs only
/// act together. `names` are the parameters'; widths are in units of each range.
pub fn identifiability_words(names: &[String], summary: &Summary) -> Vec<String> {
    let mut out = Vec::new();
    for (name, m) in names.iter().zip(&summary.marginals) {
        let verdict = Identified::of(m.width_ratio);
        out.push(format!(
            "{name}: {} (the 95 % interval spans {:.0} % of the range{})",
            verdict.words(),
            100.0 * m.width_ratio,
            match verdict {
                Identified::No => "; a posterior as flat as the prior spans 95 %",
                _ => "",
            }
        ));
    }
    for r in &summary.ridges {
        let (a, b) = r.pair;
        let narrow = summary
            .axes
            .iter()
            .min_by(|x, y| x.sd.total_cmp(&y.sd))
            .cloned();
        let wide = summary.axes.first().cloned();
        let along = match (narrow, wide) {
            (Some(n), Some(w)) => format!(
                "; the tests fix the combination {:.2}·{} {} {:.2}·{} (in units of each range) to ± {:.3} and leave the other direction to ± {:.3}",
                n.direction[a],
                names[a],
                if n.direction[b] < 0.0 { "−" } else { "+" },
                n.direction[b].abs(),
                names[b],
                1.96 * n.sd,
                1.96 * w.sd
            ),
            _ => String::new(),
        };
        out.push(format!(
            "{} and {} lie on a ridge (correlation {:.2}): only a combination of the two is identified{along}",
            names[a], names[b], r.correlation
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// A Gaussian posterior N(0.4, 0.05²) × N(0.6, 0.1²) with correlation 0.6, well inside the
    /// cube: the sampler's moments match.
    #[test]
    fn samples_a_correlated_gaussian() {
        let (m, s, rho) = ([0.4, 0.6], [0.05, 0.1], 0.6);
        let ll = |u: &[f64]| {
            let a = (u[0] - m[0]) / s[0];
            let b = (u[1] - m[1]) / s[1];
            -0.5 * (a * a - 2.0 * rho * a * b + b * b) / (1.0 - rho * rho)
        };
        let mut rng = Pcg64::seed_from_u64(1);
        let x = sample(&ll, 2, 2000, &mut rng);
        let summary = summarise(&x, &[(0.0, 1.0), (0.0, 1.0)]);
        for j in 0..2 {
            assert!(
                (summary.marginals[j].mean - m[j]).abs() < 0.01,
                "{summary:?}"
            );
            assert!(
                (summary.marginals[j].sd / s[j] - 1.0).abs() < 0.1,
                "{summary:?}"
            );
        }
        assert!(
            (summary.correlation[0][1] - rho).abs() < 0.06,
            "{summary:?}"
        );
    }

    #[test]
    fn eigen_of_a_known_matrix() {
        let (values, vectors) = symmetric_eigen(&[2.0, 1.0, 1.0, 2.0], 2);
        let mut sorted = values.clone();
        sorted.sort_by(f64::total_cmp);
        assert!((sorted[0] - 1.0).abs() < 1e-12 && (sorted[1] - 3.0).abs() < 1e-12);
        let k = if values[0] > values[1] { 0 } else { 1 };
        assert!((vectors[k].abs() - 0.5f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn a_flat_posterior_is_not_identified() {
        let ll = |_: &[f64]| 0.0;
        let mut rng = Pcg64::seed_from_u64(2);
        let x = sample(&ll, 1, 1000, &mut rng);
        let s = summarise(&x, &[(0.0, 2.0)]);
        assert_eq!(Identified::of(s.marginals[0].width_ratio), Identified::No);
        assert!((s.marginals[0].mean - 1.0).abs() < 0.05);
    }
}
