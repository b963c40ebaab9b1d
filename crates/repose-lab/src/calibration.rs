//! Noise-aware calibration of one parameter against a target response.
//!
//! The problem: choose x (here the rolling-friction coefficient μ_roll [-]) so that the *mean*
//! response y(x) (the angle of repose [°]) equals a target T (the experiment's angle). Every
//! simulation returns y with scatter (the paper's SD is about 0.9° at one setting, §3.2), so
//! bisecting on single runs chases noise. Instead:
//!
//! 1. run a design of points x_i with repeats ([`propose_design`]);
//! 2. fit the mean response by weighted least squares, a line or a quadratic
//!    ([`PolynomialFit`]), choosing between them by an F-test ([`ModelChoice::Automatic`]);
//! 3. invert the fit at T for the estimate x̂, with a confidence interval by Fieller's theorem
//!    ([`calibrate`]);
//! 4. run again at x̂ and test those runs against the target ([`confirm`]).
//!
//! # Weighted least squares
//!
//! Observations (x_j, y_j), j = 1…N, at m distinct design points, with weights w_j; the model
//! y = f(x)ᵀβ, f(x) = (1, x) or (1, x, x²), p = 2 or 3 coefficients. Then (e.g. Draper & Smith,
//! *Applied Regression Analysis*, 3rd ed., ch. 9; Montgomery, Peck & Vining, *Introduction to
//! Linear Regression Analysis*, 5th ed., §5.5):
//!
//! - β̂ = (FᵀWF)⁻¹ FᵀW y;
//! - σ̂² = Σ w_j r_j² / (N − p), r_j = y_j − f(x_j)ᵀβ̂, and Cov(β̂) = σ̂² (FᵀWF)⁻¹ (weights known up
//!   to a common factor);
//! - the fitted mean at x, ŷ(x) = f(x)ᵀβ̂, has variance f(x)ᵀ Cov(β̂) f(x);
//! - R² = 1 − Σ w r² / Σ w (y − ȳ_w)², over the individual observations (so it is capped by the
//!   run-to-run scatter, not only by the model).
//!
//! [`Weighting::Equal`] (w = 1, the default) fits every run equally: the same β̂ as a fit to the
//! point means weighted by their repeat counts, with σ̂² pooled over all runs. It assumes the
//! scatter is the same at every x, which the paper's similar SDs across μ_roll support.
//! [`Weighting::InverseVariance`] uses w = 1/s_i², s_i the sample SD at the run's design point:
//! with 5–10 repeats s_i² itself has a relative SD of √(2/(n−1)) ≈ 50–70 %, so those weights are
//! noisy and the intervals they give are too narrow; use it only when the scatter clearly changes
//! with x and the repeats are many.
//!
//! The fit is computed in the centred, scaled variable u = (x − c)/h (c the middle of the design
//! range, h its half-width), where FᵀWF is well conditioned, and reported in x.
//!
//! # Choosing the model, and lack of fit
//!
//! - Quadratic term (extra sum of squares; Draper & Smith §6.1): F = (RSS₁ − RSS₂) / (RSS₂/(N − 3))
//!   on (1, N − 3) degrees of freedom, RSS the weighted residual sums of squares of the line and
//!   the quadratic. [`ModelChoice::Automatic`] keeps the quadratic when p < α. (The interval then
//!   ignores that the model was chosen from the same data; the coverage tests measure the effect.)
//! - Lack of fit (Draper & Smith §2.1): with replicates, RSS splits into pure error
//!   SS_pe = Σ_i Σ_j w (y_ij − ȳ_i)² on N − m degrees of freedom and SS_lof = RSS − SS_pe on m − p;
//!   F = (SS_lof/(m − p)) / (SS_pe/(N − m)). A small p says the model misses the mean response.
//!
//! # Inverting, and Fieller's interval for the root
//!
//! x̂ solves ŷ(x̂) = T. For the line, x̂ = (T − β̂₀)/β̂₁: a ratio of two correlated, normally
//! distributed estimates. Fieller's theorem (Fieller 1954, *J. R. Stat. Soc. B* 16, 175–185;
//! Draper & Smith §3.2 "inverse regression") gives the exact confidence set for such a ratio:
//! the x for which T is a plausible mean response,
//!
//! ```text
//! { x : (ŷ(x) − T)² ≤ t² · (Var ŷ(x) + Var T) },   t = t_{(1+level)/2, ν}.
//! ```
//!
//! For the line, with V = Cov(β̂) and d = β̂₀ − T, this is A x² + 2B x + C ≤ 0 with
//! A = β̂₁² − t² V₁₁, B = d β̂₁ − t² V₀₁, C = d² − t² (V₀₀ + Var T). When A > 0 (equivalently
//! g = t² V₁₁/β̂₁² < 1: the slope is significantly non-zero) it is the bounded interval between
//! the roots (−B ± √(B² − AC))/A, which is *not* symmetric about x̂. When g ≥ 1 the set is
//! unbounded and the data do not locate the root. The delta method (x̂ ± t·se, se from a first-
//! order expansion of the ratio) is the g → 0 limit of the same interval: it is close when g is
//! small and too narrow and wrongly symmetric when the slope is uncertain, so it is not used.
//!
//! For the quadratic the same set is bounded by the zeros of a quartic; the interval reported is
//! the connected part of the set that holds x̂, found by stepping out from x̂ and bisecting.
//!
//! The target may be exact ([`Target::Value`]) or itself a measured mean ([`Target::Measured`],
//! e.g. the experiment's 24.1° ± 0.7°, n = 6), whose variance s²/n then adds to Var ŷ as above;
//! ν is then the Welch–Satterthwaite combination of the fit's N − p and the target's n − 1,
//! evaluated at x̂ (an approximation: the variance of ŷ changes with x).

use std::fmt;
use std::ops::RangeInclusive;

use thiserror::Error;

use crate::stats::{
    Interval, Sample, StatsError, Summary, TTest, one_sample_t_test, t_quantile, welch_t_test,
};

/// One run: the parameter and the response it gave.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trial {
    /// The parameter x (for the paper, μ_roll [-])
    pub x: f64,
    /// The response y (for the paper, the angle of repose [°])
    pub y: f64,
}

impl Trial {
    /// A run at `x` that gave `y`.
    pub fn new(x: f64, y: f64) -> Trial {
        Trial { x, y }
    }
}

/// The polynomial fitted to the mean response.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Model {
    /// y = c₀ + c₁ x
    Linear,
    /// y = c₀ + c₁ x + c₂ x²
    Quadratic,
}

impl Model {
    /// Number of coefficients p.
    pub fn coefficients(self) -> usize {
        match self {
            Model::Linear => 2,
            Model::Quadratic => 3,
        }
    }
}

/// How the model is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ModelChoice {
    /// Always a line
    Linear,
    /// Always a quadratic
    Quadratic,
    /// A quadratic when the F-test of its x² term has p < `alpha`, else a line
    Automatic {
        /// Significance level of the F-test [-]
        alpha: f64,
    },
}

/// How the runs are weighted (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Weighting {
    /// Every run counts the same (constant scatter)
    Equal,
    /// Each run weighs 1/s², s the sample SD of the runs at its design point
    InverseVariance,
}

/// The response to match.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Target {
    /// A value taken as exact [unit of y]
    Value(f64),
    /// A measured mean with its scatter and count, whose uncertainty s²/n widens the interval
    Measured(Summary),
}

impl Target {
    /// The target value T [unit of y].
    pub fn value(&self) -> f64 {
        match self {
            Target::Value(v) => *v,
            Target::Measured(s) => s.mean,
        }
    }

    /// Variance of T: 0, or s²/n [unit of y²].
    pub fn variance(&self) -> f64 {
        match self {
            Target::Value(_) => 0.0,
            Target::Measured(s) => s.variance() / s.n as f64,
        }
    }
}

/// Options of [`calibrate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationOptions {
    /// Which model
    pub model: ModelChoice,
    /// How runs are weighted
    pub weighting: Weighting,
    /// Confidence level of the interval, e.g. 0.95 [-]
    pub confidence: f64,
}

impl Default for CalibrationOptions {
    /// Automatic model choice at α = 0.05, equal weights, 95 % confidence.
    fn default() -> Self {
        CalibrationOptions {
            model: ModelChoice::Automatic { alpha: 0.05 },
            weighting: Weighting::Equal,
            confidence: 0.95,
        }
    }
}

/// Why a calibration could not be made.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CalibrationError {
    /// A run's x or y is NaN or infinite.
    #[error("run {index}: x = {x}, y = {y} is not finite")]
    NonFinite {
        /// Index of the run
        index: usize,
        /// Its parameter
        x: f64,
        /// Its response
        y: f64,
    },
    /// Fewer distinct design points than the model has coefficients.
    #[error(
        "{distinct} distinct design point(s) for a {model:?} fit, which needs {needed}; add design points"
    )]
    TooFewDesignPoints {
        /// Distinct x values
        distinct: usize,
        /// The model
        model: Model,
        /// Distinct x values needed
        needed: usize,
    },
    /// No residual degrees of freedom: as many runs as coefficients.
    #[error(
        "{runs} run(s) for {coefficients} coefficients leave no residual degrees of freedom; repeat runs"
    )]
    TooFewRuns {
        /// Runs
        runs: usize,
        /// Coefficients
        coefficients: usize,
    },
    /// Inverse-variance weights need two runs with different responses at every design point.
    #[error(
        "inverse-variance weights need at least two differing responses at x = {x}; use Weighting::Equal or add repeats"
    )]
    NoVarianceAt {
        /// The design point
        x: f64,
    },
    /// The fitted response does not change with x.
    #[error("the fitted response is flat (slope {slope}); it cannot be inverted")]
    FlatResponse {
        /// The fitted slope
        slope: f64,
    },
    /// The fitted quadratic never reaches the target.
    #[error("the fitted quadratic never reaches the target {target}; its extremum is {extremum}")]
    NoRoot {
        /// The target
        target: f64,
        /// The value at the quadratic's vertex
        extremum: f64,
    },
    /// The fitted quadratic reaches the target twice inside the design range.
    #[error(
        "the fitted quadratic reaches the target at both x = {0} and x = {1} inside the design range; narrow the range"
    )]
    AmbiguousRoot(f64, f64),
    /// A level or α outside (0, 1).
    #[error("the level {0} is not strictly between 0 and 1")]
    InvalidLevel(f64),
    /// A design that cannot be made.
    #[error("invalid design: {0}")]
    InvalidDesign(String),
    /// A statistic failed.
    #[error(transparent)]
    Stats(#[from] StatsError),
}

/// A fitted coefficient.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coefficient {
    /// Estimate [unit of y per unit of xᵏ]
    pub value: f64,
    /// Standard error of the estimate [same unit]
    pub standard_error: f64,
}

/// An F-test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FTest {
    /// The F statistic [-]
    pub f: f64,
    /// Numerator degrees of freedom [-]
    pub df_numerator: f64,
    /// Denominator degrees of freedom [-]
    pub df_denominator: f64,
    /// P(F > f) [-]
    pub p: f64,
}

impl FTest {
    fn new(f: f64, df_numerator: f64, df_denominator: f64) -> Result<FTest, CalibrationError> {
        use statrs::distribution::{ContinuousCDF, FisherSnedecor};
        let dist = FisherSnedecor::new(df_numerator, df_denominator).map_err(|e| {
            StatsError::Distribution(df_denominator, format!("F distribution: {e}"))
        })?;
        let p = if f.is_finite() {
            dist.sf(f.max(0.0))
        } else {
            0.0
        };
        Ok(FTest {
            f,
            df_numerator,
            df_denominator,
            p,
        })
    }
}

const MAX_P: usize = 3;
type Matrix = [[f64; MAX_P]; MAX_P];

/// A polynomial fitted to the runs by weighted least squares.
#[derive(Debug, Clone, PartialEq)]
pub struct PolynomialFit {
    /// Line or quadratic
    pub model: Model,
    /// Coefficients c₀, c₁(, c₂) of 1, x(, x²), with standard errors
    pub coefficients: Vec<Coefficient>,
    /// Residual standard deviation √(Σ r² / (N − p)), unweighted [unit of y]
    pub residual_sd: f64,
    /// Weighted R² over the individual runs [-]
    pub r_squared: f64,
    /// Residual degrees of freedom N − p
    pub degrees_of_freedom: usize,
    /// Runs used N
    pub observations: usize,
    /// Distinct design points m
    pub design_points: usize,
    /// Weighting used
    pub weighting: Weighting,
    /// Lowest and highest x of the design
    pub x_range: (f64, f64),
    /// Weighted residual sum of squares Σ w r²
    weighted_rss: f64,
    /// Pure-error sum of squares and its degrees of freedom (weighted)
    pure_error: (f64, usize),
    centre: f64,
    half_width: f64,
    /// Coefficients in u = (x − centre)/half_width
    beta: [f64; MAX_P],
    /// Their covariance
    covariance: Matrix,
}

fn basis(u: f64) -> [f64; MAX_P] {
    [1.0, u, u * u]
}

impl PolynomialFit {
    /// Fits `model` to the runs.
    pub fn fit(
        trials: &[Trial],
        model: Model,
        weighting: Weighting,
    ) -> Result<PolynomialFit, CalibrationError> {
        for (index, t) in trials.iter().enumerate() {
            if !(t.x.is_finite() && t.y.is_finite()) {
                return Err(CalibrationError::NonFinite {
                    index,
                    x: t.x,
                    y: t.y,
                });
            }
        }
        let p = model.coefficients();
        let groups = group_by_x(trials);
        if groups.len() < p {
            return Err(CalibrationError::TooFewDesignPoints {
                distinct: groups.len(),
                model,
                needed: p,
            });
        }
        let n = trials.len();
        if n <= p {
            return Err(CalibrationError::TooFewRuns {
                runs: n,
                coefficients: p,
            });
        }
        let weights = weights(trials, &groups, weighting)?;
        let x_min = groups.first().map_or(0.0, |g| g.x);
        let x_max = groups.last().map_or(0.0, |g| g.x);
        let centre = 0.5 * (x_min + x_max);
        let half_width = 0.5 * (x_max - x_min);

        // Normal equations in u.
        let mut ftwf = [[0.0; MAX_P]; MAX_P];
        let mut ftwy = [0.0; MAX_P];
        for (t, &w) in trials.iter().zip(&weights) {
            let f = basis((t.x - centre) / half_width);
            for r in 0..p {
                ftwy[r] += w * f[r] * t.y;
                for c in 0..p {
                    ftwf[r][c] += w * f[r] * f[c];
                }
            }
        }
        let inverse = invert_spd(&ftwf, p).ok_or(CalibrationError::TooFewDesignPoints {
            distinct: groups.len(),
            model,
            needed: p,
        })?;
        let mut beta = [0.0; MAX_P];
        for r in 0..p {
            beta[r] = (0..p).map(|c| inverse[r][c] * ftwy[c]).sum();
        }
        let at = |x: f64| -> f64 {
            let f = basis((x - centre) / half_width);
            (0..p).map(|k| f[k] * beta[k]).sum()
        };
        let (mut weighted_rss, mut rss) = (0.0, 0.0);
        for (t, &w) in trials.iter().zip(&weights) {
            let r = t.y - at(t.x);
            weighted_rss += w * r * r;
            rss += r * r;
        }
        let df = n - p;
        let scale = weighted_rss / df as f64;
        let mut covariance = [[0.0; MAX_P]; MAX_P];
        for r in 0..p {
            for c in 0..p {
                covariance[r][c] = scale * inverse[r][c];
            }
        }
        let w_sum: f64 = weights.iter().sum();
        let y_mean = trials
            .iter()
            .zip(&weights)
            .map(|(t, w)| w * t.y)
            .sum::<f64>()
            / w_sum;
        let total: f64 = trials
            .iter()
            .zip(&weights)
            .map(|(t, w)| w * (t.y - y_mean).powi(2))
            .sum();
        let r_squared = if total > 0.0 {
            1.0 - weighted_rss / total
        } else {
            1.0
        };
        let mut pure_error = (0.0, n - groups.len());
        for g in &groups {
            let ws: f64 = g.indices.iter().map(|&i| weights[i]).sum();
            let mean = g
                .indices
                .iter()
                .map(|&i| weights[i] * trials[i].y)
                .sum::<f64>()
                / ws;
            pure_error.0 += g
                .indices
                .iter()
                .map(|&i| weights[i] * (trials[i].y - mean).powi(2))
                .sum::<f64>();
        }

        let mut fit = PolynomialFit {
            model,
            coefficients: Vec::new(),
            residual_sd: (rss / df as f64).sqrt(),
            r_squared,
            degrees_of_freedom: df,
            observations: n,
            design_points: groups.len(),
            weighting,
            x_range: (x_min, x_max),
            weighted_rss,
            pure_error,
            centre,
            half_width,
            beta,
            covariance,
        };
        let (values, cov_x) = fit.coefficients_in_x();
        fit.coefficients = (0..p)
            .map(|k| Coefficient {
                value: values[k],
                standard_error: cov_x[k][k].max(0.0).sqrt(),
            })
            .collect();
        Ok(fit)
    }

    /// Coefficients of 1, x, x² and their covariance, from those in u by the linear map J:
    /// with u = (x − c)/h, c₀ = b₀ − b₁c/h + b₂c²/h², c₁ = b₁/h − 2b₂c/h², c₂ = b₂/h²;
    /// Cov_x = J Cov_u Jᵀ.
    fn coefficients_in_x(&self) -> ([f64; MAX_P], Matrix) {
        let p = self.model.coefficients();
        let (c, h) = (self.centre, self.half_width);
        let mut j = [
            [1.0, -c / h, c * c / (h * h)],
            [0.0, 1.0 / h, -2.0 * c / (h * h)],
            [0.0, 0.0, 1.0 / (h * h)],
        ];
        if p < MAX_P {
            for row in j.iter_mut() {
                row[2] = 0.0;
            }
            j[2] = [0.0; MAX_P];
        }
        let mut values = [0.0; MAX_P];
        let mut cov = [[0.0; MAX_P]; MAX_P];
        for r in 0..p {
            values[r] = (0..p).map(|k| j[r][k] * self.beta[k]).sum();
            for s in 0..p {
                cov[r][s] = (0..p)
                    .map(|a| {
                        (0..p)
                            .map(|b| j[r][a] * self.covariance[a][b] * j[s][b])
                            .sum::<f64>()
                    })
                    .sum();
            }
        }
        (values, cov)
    }

    /// Covariance of the coefficients `i` and `j` of 1, x, x² [unit of y² per xⁱ⁺ʲ].
    pub fn covariance(&self, i: usize, j: usize) -> f64 {
        let p = self.model.coefficients();
        if i >= p || j >= p {
            return 0.0;
        }
        self.coefficients_in_x().1[i][j]
    }

    fn u(&self, x: f64) -> f64 {
        (x - self.centre) / self.half_width
    }

    fn mean_at_u(&self, u: f64) -> f64 {
        let f = basis(u);
        (0..self.model.coefficients())
            .map(|k| f[k] * self.beta[k])
            .sum()
    }

    fn variance_at_u(&self, u: f64) -> f64 {
        let p = self.model.coefficients();
        let f = basis(u);
        let mut v = 0.0;
        for r in 0..p {
            for c in 0..p {
                v += f[r] * self.covariance[r][c] * f[c];
            }
        }
        v.max(0.0)
    }

    /// The fitted mean response ŷ(x) [unit of y].
    pub fn mean_at(&self, x: f64) -> f64 {
        self.mean_at_u(self.u(x))
    }

    /// Standard error of the fitted mean, √(f(x)ᵀ Cov(β̂) f(x)) [unit of y].
    pub fn standard_error_at(&self, x: f64) -> f64 {
        self.variance_at_u(self.u(x)).sqrt()
    }

    /// dŷ/dx at x [unit of y per unit of x].
    pub fn slope_at(&self, x: f64) -> f64 {
        let u = self.u(x);
        let b = &self.beta;
        let du = match self.model {
            Model::Linear => b[1],
            Model::Quadratic => b[1] + 2.0 * b[2] * u,
        };
        du / self.half_width
    }

    /// The lack-of-fit F-test, when there are replicates (N > m) and spare design points (m > p).
    pub fn lack_of_fit(&self) -> Option<FTest> {
        let p = self.model.coefficients();
        let (ss_pe, df_pe) = self.pure_error;
        let df_lof = self.design_points.checked_sub(p)?;
        if df_lof == 0 || df_pe == 0 || ss_pe <= 0.0 {
            return None;
        }
        let ss_lof = (self.weighted_rss - ss_pe).max(0.0);
        let f = (ss_lof / df_lof as f64) / (ss_pe / df_pe as f64);
        FTest::new(f, df_lof as f64, df_pe as f64).ok()
    }
}

/// Runs that share one x.
struct Group {
    x: f64,
    indices: Vec<usize>,
}

/// Groups the runs by exactly equal x, in increasing x.
fn group_by_x(trials: &[Trial]) -> Vec<Group> {
    let mut order: Vec<usize> = (0..trials.len()).collect();
    order.sort_by(|&a, &b| trials[a].x.total_cmp(&trials[b].x));
    let mut groups: Vec<Group> = Vec::new();
    for i in order {
        match groups.last_mut() {
            Some(g) if g.x == trials[i].x => g.indices.push(i),
            _ => groups.push(Group {
                x: trials[i].x,
                indices: vec![i],
            }),
        }
    }
    groups
}

fn weights(
    trials: &[Trial],
    groups: &[Group],
    weighting: Weighting,
) -> Result<Vec<f64>, CalibrationError> {
    let mut w = vec![1.0; trials.len()];
    if weighting == Weighting::InverseVariance {
        for g in groups {
            let ys: Vec<f64> = g.indices.iter().map(|&i| trials[i].y).collect();
            let sd = Sample::of(&ys).map(|s| s.sd).unwrap_or(0.0);
            if sd <= 0.0 {
                return Err(CalibrationError::NoVarianceAt { x: g.x });
            }
            for &i in &g.indices {
                w[i] = 1.0 / (sd * sd);
            }
        }
    }
    Ok(w)
}

/// Inverse of the leading p × p block of a symmetric positive-definite matrix by Cholesky
/// factorisation; `None` when it is singular (relative pivot below 1e-12).
#[allow(clippy::needless_range_loop)] // index loops read like the formulas
fn invert_spd(a: &Matrix, p: usize) -> Option<Matrix> {
    let mut l = [[0.0; MAX_P]; MAX_P];
    let trace: f64 = (0..p).map(|i| a[i][i]).sum();
    for i in 0..p {
        for j in 0..=i {
            let s: f64 = a[i][j] - (0..j).map(|k| l[i][k] * l[j][k]).sum::<f64>();
            if i == j {
                if s.is_nan() || s <= 1e-12 * trace {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    // L⁻¹ by forward substitution, then A⁻¹ = L⁻ᵀ L⁻¹.
    let mut li = [[0.0; MAX_P]; MAX_P];
    for i in 0..p {
        li[i][i] = 1.0 / l[i][i];
        for j in 0..i {
            let s: f64 = (j..i).map(|k| l[i][k] * li[k][j]).sum();
            li[i][j] = -s / l[i][i];
        }
    }
    let mut inv = [[0.0; MAX_P]; MAX_P];
    for i in 0..p {
        for j in 0..p {
            inv[i][j] = (i.max(j)..p).map(|k| li[k][i] * li[k][j]).sum();
        }
    }
    Some(inv)
}

/// The confidence set for the root, as the connected part of it that holds the estimate.
///
/// `None` at an end means the set does not end on that side: for the line, it is truly
/// unbounded (Fieller's g ≥ 1, or the set is a ray); for the quadratic, it did not end within
/// [`SEARCH_HALF_WIDTHS`] half-widths of the design range from its middle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RootInterval {
    /// Lower end [unit of x], if bounded below
    pub lower: Option<f64>,
    /// Upper end [unit of x], if bounded above
    pub upper: Option<f64>,
}

impl RootInterval {
    /// The interval, if bounded at both ends.
    pub fn bounded(&self) -> Option<Interval> {
        Some(Interval {
            lower: self.lower?,
            upper: self.upper?,
        })
    }

    /// Whether `x` lies in it.
    pub fn contains(&self, x: f64) -> bool {
        self.lower.is_none_or(|l| l <= x) && self.upper.is_none_or(|u| x <= u)
    }
}

/// How far the quadratic's interval is searched: this many half-widths of the design range
/// from its middle (so 2.5 design widths beyond each end).
pub const SEARCH_HALF_WIDTHS: f64 = 6.0;

/// The result of [`calibrate`].
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// The estimate x̂ with ŷ(x̂) = T [unit of x]
    pub estimate: f64,
    /// Fieller's confidence interval for the root at `confidence`
    pub interval: RootInterval,
    /// Confidence level of the interval [-]
    pub confidence: f64,
    /// Degrees of freedom of the t quantile: N − p, or Welch–Satterthwaite with a measured target
    pub degrees_of_freedom: f64,
    /// Fieller's g = t² Var(slope)/slope² at x̂ [-]: near 0 the interval is nearly symmetric;
    /// at 1 or above it is unbounded
    pub g: f64,
    /// The fit inverted
    pub fit: PolynomialFit,
    /// F-test of the quadratic term (when a quadratic could be fitted)
    pub quadratic_term: Option<FTest>,
    /// Lack-of-fit test of the chosen model (when there are replicates and spare points)
    pub lack_of_fit: Option<FTest>,
    /// The target
    pub target: Target,
    /// Runs used
    pub observations: usize,
    /// Whether x̂ lies outside the design range
    pub extrapolated: bool,
}

impl fmt::Display for Calibration {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let end = |v: Option<f64>, inf: &str| v.map_or(inf.to_string(), |v| format!("{v:.5}"));
        writeln!(
            f,
            "estimate {:.5}, {:.0} % interval [{}, {}] (Fieller, ν = {:.1}, g = {:.3}){}",
            self.estimate,
            100.0 * self.confidence,
            end(self.interval.lower, "-inf"),
            end(self.interval.upper, "+inf"),
            self.degrees_of_freedom,
            self.g,
            if self.extrapolated {
                ", extrapolated beyond the design"
            } else {
                ""
            }
        )?;
        let names = ["c0", "c1 (x)", "c2 (x^2)"];
        write!(
            f,
            "{:?} fit to {} runs at {} points:",
            self.fit.model, self.observations, self.fit.design_points
        )?;
        for (name, c) in names.iter().zip(&self.fit.coefficients) {
            write!(f, " {name} = {:.4} ± {:.4};", c.value, c.standard_error)?;
        }
        write!(
            f,
            " residual SD {:.3}, R² {:.3}",
            self.fit.residual_sd, self.fit.r_squared
        )?;
        if let Some(q) = self.quadratic_term {
            write!(f, "; x² term F = {:.2}, p = {:.3}", q.f, q.p)?;
        }
        if let Some(l) = self.lack_of_fit {
            write!(f, "; lack of fit F = {:.2}, p = {:.3}", l.f, l.p)?;
        }
        Ok(())
    }
}

/// Fits the runs, inverts the fit at the target and gives Fieller's interval for the root
/// (formulas in the module documentation).
pub fn calibrate(
    trials: &[Trial],
    target: Target,
    options: &CalibrationOptions,
) -> Result<Calibration, CalibrationError> {
    let level = options.confidence;
    if !(level > 0.0 && level < 1.0) {
        return Err(CalibrationError::InvalidLevel(level));
    }
    if let Target::Measured(s) = &target {
        Summary::new(s.mean, s.sd, s.n)?;
    } else if !target.value().is_finite() {
        return Err(StatsError::NonFinite {
            what: "the target",
            value: target.value(),
        }
        .into());
    }
    let linear = PolynomialFit::fit(trials, Model::Linear, options.weighting)?;
    let quadratic = PolynomialFit::fit(trials, Model::Quadratic, options.weighting).ok();
    let quadratic_term = match &quadratic {
        Some(q) if q.weighted_rss > 0.0 => Some(FTest::new(
            (linear.weighted_rss - q.weighted_rss).max(0.0)
                / (q.weighted_rss / q.degrees_of_freedom as f64),
            1.0,
            q.degrees_of_freedom as f64,
        )?),
        _ => None,
    };
    let fit = match options.model {
        ModelChoice::Linear => linear,
        ModelChoice::Quadratic => PolynomialFit::fit(trials, Model::Quadratic, options.weighting)?,
        ModelChoice::Automatic { alpha } => {
            if !(alpha > 0.0 && alpha < 1.0) {
                return Err(CalibrationError::InvalidLevel(alpha));
            }
            match (quadratic, quadratic_term) {
                (Some(q), Some(test)) if test.p < alpha => q,
                _ => linear,
            }
        }
    };
    let t_value = target.value();
    let u_hat = invert(&fit, t_value)?;
    let estimate = fit.centre + fit.half_width * u_hat;

    // Degrees of freedom: the fit's, or Welch–Satterthwaite with a measured target, at x̂.
    let fit_df = fit.degrees_of_freedom as f64;
    let v_fit = fit.variance_at_u(u_hat);
    let v_target = target.variance();
    let degrees_of_freedom = match &target {
        Target::Measured(s) if v_target > 0.0 => {
            let target_df = (s.n - 1) as f64;
            (v_fit + v_target).powi(2) / (v_fit * v_fit / fit_df + v_target * v_target / target_df)
        }
        _ => fit_df,
    };
    let t = t_quantile(0.5 * (1.0 + level), degrees_of_freedom)?;
    let t2 = t * t;

    // Fieller's g at x̂: the slope's squared relative uncertainty times t².
    let slope_u = match fit.model {
        Model::Linear => fit.beta[1],
        Model::Quadratic => fit.beta[1] + 2.0 * fit.beta[2] * u_hat,
    };
    let slope_var_u = match fit.model {
        Model::Linear => fit.covariance[1][1],
        Model::Quadratic => {
            let c = &fit.covariance;
            c[1][1] + 4.0 * u_hat * c[1][2] + 4.0 * u_hat * u_hat * c[2][2]
        }
    };
    let g = t2 * slope_var_u / (slope_u * slope_u);

    let interval_u = match fit.model {
        Model::Linear => fieller_line(&fit, t_value, v_target, t2, u_hat),
        Model::Quadratic => search_interval(&fit, t_value, v_target, t2, u_hat),
    };
    let to_x = |u: f64| fit.centre + fit.half_width * u;
    let interval = RootInterval {
        lower: interval_u.0.map(to_x),
        upper: interval_u.1.map(to_x),
    };
    let (x_min, x_max) = fit.x_range;
    Ok(Calibration {
        estimate,
        interval,
        confidence: level,
        degrees_of_freedom,
        g,
        lack_of_fit: fit.lack_of_fit(),
        observations: fit.observations,
        extrapolated: estimate < x_min || estimate > x_max,
        quadratic_term,
        target,
        fit,
    })
}

/// Solves ŷ(u) = T in u.
fn invert(fit: &PolynomialFit, target: f64) -> Result<f64, CalibrationError> {
    let b = &fit.beta;
    let d = b[0] - target;
    let scale = b[0].abs().max(b[1].abs()).max(target.abs()).max(1e-300);
    let flat = |slope: f64| CalibrationError::FlatResponse {
        slope: slope / fit.half_width,
    };
    let linear_root = || {
        if b[1].abs() <= 1e-12 * scale {
            Err(flat(b[1]))
        } else {
            Ok(-d / b[1])
        }
    };
    if fit.model == Model::Linear || b[2].abs() <= 1e-12 * scale {
        return linear_root();
    }
    let (a2, a1) = (b[2], b[1]);
    let disc = a1 * a1 - 4.0 * a2 * d;
    if disc < 0.0 {
        let vertex = -a1 / (2.0 * a2);
        return Err(CalibrationError::NoRoot {
            target,
            extremum: fit.mean_at_u(vertex),
        });
    }
    // Numerically stable roots (Press et al., Numerical Recipes, §5.6).
    let q = -0.5 * (a1 + a1.signum() * disc.sqrt());
    let mut roots = [q / a2, if q != 0.0 { d / q } else { q / a2 }];
    roots.sort_by(f64::total_cmp);
    let inside: Vec<f64> = roots
        .iter()
        .copied()
        .filter(|u| (-1.0..=1.0).contains(u))
        .collect();
    match inside.as_slice() {
        [u] => Ok(*u),
        [u0, u1] if u0 != u1 => Err(CalibrationError::AmbiguousRoot(
            fit.centre + fit.half_width * u0,
            fit.centre + fit.half_width * u1,
        )),
        [u, ..] => Ok(*u),
        [] => {
            // Neither inside the design range: the root nearest to it (an extrapolation).
            let distance = |u: f64| (u.abs() - 1.0).max(0.0);
            Ok(if distance(roots[0]) <= distance(roots[1]) {
                roots[0]
            } else {
                roots[1]
            })
        }
    }
}

/// Fieller's interval for the line, in u (module documentation).
fn fieller_line(
    fit: &PolynomialFit,
    target: f64,
    v_target: f64,
    t2: f64,
    u_hat: f64,
) -> (Option<f64>, Option<f64>) {
    let (b0, b1) = (fit.beta[0], fit.beta[1]);
    let v = &fit.covariance;
    let d = b0 - target;
    let a = b1 * b1 - t2 * v[1][1];
    let b = d * b1 - t2 * v[0][1];
    let c = d * d - t2 * (v[0][0] + v_target);
    let disc = b * b - a * c;
    if disc <= 0.0 {
        // Only possible when a ≤ 0: the set is every x.
        return (None, None);
    }
    let (r1, r2) = {
        let s = disc.sqrt();
        let (p, q) = ((-b - s) / a, (-b + s) / a);
        (p.min(q), p.max(q))
    };
    if a > 0.0 {
        (Some(r1), Some(r2))
    } else if u_hat <= r1 {
        (None, Some(r1))
    } else {
        (Some(r2), None)
    }
}

/// The connected part of {u : (ŷ(u) − T)² ≤ t² (Var ŷ(u) + Var T)} that holds û, by stepping
/// out from û in steps of 1 % of the design's half-width and bisecting the step that leaves it.
fn search_interval(
    fit: &PolynomialFit,
    target: f64,
    v_target: f64,
    t2: f64,
    u_hat: f64,
) -> (Option<f64>, Option<f64>) {
    let q = |u: f64| (fit.mean_at_u(u) - target).powi(2) - t2 * (fit.variance_at_u(u) + v_target);
    let step = 0.01;
    let edge = |direction: f64| -> Option<f64> {
        let mut inside = u_hat;
        loop {
            let next = inside + direction * step;
            if next.abs() > SEARCH_HALF_WIDTHS {
                return None;
            }
            if q(next) > 0.0 {
                let (mut a, mut b) = (inside, next);
                for _ in 0..60 {
                    let m = 0.5 * (a + b);
                    if q(m) > 0.0 {
                        b = m;
                    } else {
                        a = m;
                    }
                }
                return Some(0.5 * (a + b));
            }
            inside = next;
        }
    };
    (edge(-1.0), edge(1.0))
}

/// One design point: a parameter value and how many runs to make there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DesignPoint {
    /// The parameter x [unit of x]
    pub x: f64,
    /// Runs at it
    pub repeats: usize,
}

/// A calibration design: evenly spaced points with repeats.
#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    /// The points, in increasing x
    pub points: Vec<DesignPoint>,
}

impl Design {
    /// Every run's x, point by point.
    pub fn runs(&self) -> Vec<f64> {
        self.points
            .iter()
            .flat_map(|p| std::iter::repeat_n(p.x, p.repeats))
            .collect()
    }

    /// Total number of runs.
    pub fn total_runs(&self) -> usize {
        self.points.iter().map(|p| p.repeats).sum()
    }
}

/// `points` evenly spaced values over `range`, ends included, each to be run `repeats` times.
///
/// Even spacing with both ends keeps the design able to show curvature (three or more points
/// allow the quadratic and, with repeats, the lack-of-fit test) and puts the root inside the
/// range, where the interval is narrowest (its width grows with the distance from the design's
/// mean). At least 2 points and 1 repeat; 4–6 points with 5–10 repeats suit the paper's scatter.
pub fn propose_design(
    range: RangeInclusive<f64>,
    points: usize,
    repeats: usize,
) -> Result<Design, CalibrationError> {
    let (lo, hi) = (*range.start(), *range.end());
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return Err(CalibrationError::InvalidDesign(format!(
            "the range {lo}..={hi} must be finite with start < end"
        )));
    }
    if points < 2 {
        return Err(CalibrationError::InvalidDesign(format!(
            "{points} point(s): at least 2 are needed for a line"
        )));
    }
    if repeats < 1 {
        return Err(CalibrationError::InvalidDesign(
            "at least one repeat per point is needed".to_string(),
        ));
    }
    let step = (hi - lo) / (points - 1) as f64;
    Ok(Design {
        points: (0..points)
            .map(|i| DesignPoint {
                x: if i + 1 == points {
                    hi
                } else {
                    lo + step * i as f64
                },
                repeats,
            })
            .collect(),
    })
}

/// The outcome of [`confirm`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Confirmation {
    /// The confirmation runs' statistics
    pub sample: Sample,
    /// Their t-test against the target: one-sample for [`Target::Value`], Welch for
    /// [`Target::Measured`]
    pub test: TTest,
    /// Whether the runs are consistent with the target at the level used (not significant)
    pub consistent: bool,
}

/// Tests runs made at the estimate against the target at significance `alpha` (two-sided).
pub fn confirm(
    responses: &[f64],
    target: &Target,
    alpha: f64,
) -> Result<Confirmation, CalibrationError> {
    if !(alpha > 0.0 && alpha < 1.0) {
        return Err(CalibrationError::InvalidLevel(alpha));
    }
    let sample = Sample::of(responses)?;
    let test = match target {
        Target::Value(v) => one_sample_t_test(&sample.summary(), *v)?,
        Target::Measured(s) => welch_t_test(&sample.summary(), s)?,
    };
    Ok(Confirmation {
        sample,
        test,
        consistent: !test.significant(alpha),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SplitMix64 (Steele, Lea & Flood 2014) with Box–Muller normals: a small, fixed generator
    /// so the tests do not depend on a random-number crate's versions.
    struct Rng(u64);

    impl Rng {
        fn next_u64(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }

        /// Uniform in (0, 1].
        fn uniform(&mut self) -> f64 {
            ((self.next_u64() >> 11) as f64 + 1.0) / (1u64 << 53) as f64
        }

        fn normal(&mut self) -> f64 {
            let (u1, u2) = (self.uniform(), self.uniform());
            (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
        }
    }

    /// The paper's §3.2: 20.1° at μ_roll = 0 and 29.9° at 0.05, "largely linear", SD 0.9°.
    fn paper_line(x: f64) -> f64 {
        20.1 + 196.0 * x
    }
    const PAPER_SD: f64 = 0.9;
    /// The root of 20.1 + 196 x = 23.7.
    const PAPER_ROOT: f64 = 3.6 / 196.0;

    fn simulate(
        design: &Design,
        response: impl Fn(f64) -> f64,
        sd: f64,
        rng: &mut Rng,
    ) -> Vec<Trial> {
        design
            .runs()
            .into_iter()
            .map(|x| Trial::new(x, response(x) + sd * rng.normal()))
            .collect()
    }

    #[test]
    fn design_is_evenly_spaced_with_both_ends() {
        let d = propose_design(0.0..=0.05, 6, 5).unwrap();
        let xs: Vec<f64> = d.points.iter().map(|p| p.x).collect();
        for (x, want) in xs.iter().zip([0.0, 0.01, 0.02, 0.03, 0.04, 0.05]) {
            assert!((x - want).abs() < 1e-15, "{xs:?}");
        }
        assert_eq!(d.points[5].x, 0.05);
        assert_eq!(d.total_runs(), 30);
        assert_eq!(d.runs().len(), 30);
        assert!(propose_design(0.05..=0.0, 6, 5).is_err());
        assert!(propose_design(0.0..=0.05, 1, 5).is_err());
        assert!(propose_design(0.0..=0.05, 3, 0).is_err());
        assert!(propose_design(0.0..=f64::NAN, 3, 2).is_err());
    }

    #[test]
    fn line_fit_matches_scipy_linregress_and_fieller_by_hand() {
        // Data: x = 0, 0.01, …, 0.05, two runs each.
        // python3 -c "
        // import numpy as np; from scipy import stats
        // x = np.repeat([0, .01, .02, .03, .04, .05], 2)
        // y = np.array([20.3, 19.6, 22.4, 21.7, 24.5, 23.6, 26.3, 25.8, 27.7, 28.5, 30.1, 29.6])
        // r = stats.linregress(x, y); print(r.intercept, r.intercept_stderr, r.slope, r.stderr,
        //   r.rvalue**2)
        // res = y - r.intercept - r.slope*x; s2 = res @ res / 10; print(np.sqrt(s2))
        // X = np.column_stack([np.ones(12), x]); V = s2 * np.linalg.inv(X.T @ X)
        // t = stats.t.ppf(0.975, 10); d = r.intercept - 23.7
        // A = r.slope**2 - t*t*V[1,1]; B = d*r.slope - t*t*V[0,1]; C = d*d - t*t*V[0,0]
        // print((23.7 - r.intercept)/r.slope, (-B - np.sqrt(B*B - A*C))/A,
        //   (-B + np.sqrt(B*B - A*C))/A)"                       (numpy 2.4.6, scipy 1.17.1)
        // -> 20.033333333333335 0.2012007605148298 199.00000000000003 6.645442405280827
        //    0.9889712746537915
        // -> 0.39314967463634815
        // -> 0.018425460636515897 0.01702293496317885 0.019754782687169948
        let xs = [0.0, 0.01, 0.02, 0.03, 0.04, 0.05];
        let ys = [
            20.3, 19.6, 22.4, 21.7, 24.5, 23.6, 26.3, 25.8, 27.7, 28.5, 30.1, 29.6,
        ];
        let trials: Vec<Trial> = ys
            .iter()
            .enumerate()
            .map(|(i, &y)| Trial::new(xs[i / 2], y))
            .collect();
        let options = CalibrationOptions {
            model: ModelChoice::Linear,
            ..Default::default()
        };
        let c = calibrate(&trials, Target::Value(23.7), &options).unwrap();
        let close = |a: f64, b: f64, tol: f64| (a - b).abs() <= tol;
        let fit = &c.fit;
        assert_eq!(fit.model, Model::Linear);
        assert!(close(fit.coefficients[0].value, 20.033333333333335, 1e-10));
        assert!(close(
            fit.coefficients[0].standard_error,
            0.2012007605148298,
            1e-10
        ));
        assert!(close(fit.coefficients[1].value, 199.00000000000003, 1e-8));
        assert!(close(
            fit.coefficients[1].standard_error,
            6.645442405280827,
            1e-8
        ));
        assert!(close(fit.r_squared, 0.9889712746537915, 1e-10));
        assert!(close(fit.residual_sd, 0.39314967463634815, 1e-10));
        assert_eq!(
            (fit.degrees_of_freedom, fit.observations, fit.design_points),
            (10, 12, 6)
        );
        assert_eq!(c.observations, 12);
        assert!(close(c.estimate, 0.018425460636515897, 1e-12));
        let interval = c.interval.bounded().unwrap();
        assert!(close(interval.lower, 0.01702293496317885, 1e-10));
        assert!(close(interval.upper, 0.019754782687169948, 1e-10));
        assert!(!c.extrapolated);
        assert!(c.g > 0.0 && c.g < 0.01);
        // The ends satisfy Fieller's equation |ŷ − T| = t·se(ŷ).
        let t = t_quantile(0.975, 10.0).unwrap();
        for x in [interval.lower, interval.upper] {
            let lhs = (fit.mean_at(x) - 23.7).abs();
            assert!(close(lhs, t * fit.standard_error_at(x), 1e-9));
        }
        // Covariance in x agrees with the standard errors.
        assert!(close(fit.covariance(1, 1).sqrt(), 6.645442405280827, 1e-8));
        assert!(close(fit.slope_at(0.3), 199.00000000000003, 1e-8));
        let text = c.to_string();
        assert!(text.contains("estimate 0.01843"), "{text}");
    }

    #[test]
    fn f_tests_match_scipy() {
        // Data: y = 20 + 100x + 3000x² at x = 0, 0.01, …, 0.05, with fixed "noise" added,
        // three runs each.
        // python3 -c "
        // import numpy as np; from scipy import stats
        // x = np.repeat([0, .01, .02, .03, .04, .05], 3)
        // e = np.tile([-0.5, 0.1, 0.4], 6) + np.repeat([0.2, -0.3, 0.0, 0.1, -0.2, 0.3], 3)
        // y = 20 + 100*x + 3000*x*x + e
        // def rss(d): c = np.polyfit(x, y, d); r = y - np.polyval(c, x); return r @ r
        // r1, r2 = rss(1), rss(2); F = (r1 - r2)/(r2/15); print(F, stats.f.sf(F, 1, 15))
        // pe = sum(((y[i:i+3] - y[i:i+3].mean())**2).sum() for i in range(0, 18, 3))
        // F = ((r2 - pe)/3)/(pe/12); print(F, stats.f.sf(F, 3, 12))"
        //                                                       (numpy 2.4.6, scipy 1.17.1)
        // -> 66.13016587011515 7.034538644085013e-07
        // -> 0.8394557823129236 0.4979923542947054
        let xs = [0.0, 0.01, 0.02, 0.03, 0.04, 0.05];
        let within = [-0.5, 0.1, 0.4];
        let between = [0.2, -0.3, 0.0, 0.1, -0.2, 0.3];
        let mut trials = Vec::new();
        for (i, &x) in xs.iter().enumerate() {
            for e in within {
                trials.push(Trial::new(
                    x,
                    20.0 + 100.0 * x + 3000.0 * x * x + e + between[i],
                ));
            }
        }
        let c = calibrate(&trials, Target::Value(25.0), &CalibrationOptions::default()).unwrap();
        let q = c.quadratic_term.unwrap();
        assert!((q.f - 66.13016587011515).abs() < 1e-6, "{q:?}");
        assert!((q.p - 7.034538644085013e-07).abs() < 1e-9, "{q:?}");
        assert_eq!(c.fit.model, Model::Quadratic);
        let lof = c.lack_of_fit.unwrap();
        assert_eq!((lof.df_numerator, lof.df_denominator), (3.0, 12.0));
        assert!((lof.f - 0.8394557823129236).abs() < 1e-9, "{lof:?}");
        assert!((lof.p - 0.4979923542947054).abs() < 1e-9, "{lof:?}");
        // The line misses the curvature: its lack of fit is significant.
        let linear = PolynomialFit::fit(&trials, Model::Linear, Weighting::Equal).unwrap();
        assert!(linear.lack_of_fit().unwrap().p < 0.001);
    }

    /// Coverage of the 95 % interval over `trials` seeded repetitions, and the median estimate.
    fn coverage(
        response: impl Fn(f64) -> f64 + Copy,
        root: f64,
        target: Target,
        design: &Design,
        options: &CalibrationOptions,
        repetitions: u64,
    ) -> (f64, f64, usize) {
        let mut covered = 0;
        let mut quadratic = 0;
        let mut estimates = Vec::new();
        for seed in 0..repetitions {
            let mut rng = Rng(0x5EED_0000 + seed);
            let trials = simulate(design, response, PAPER_SD, &mut rng);
            let c = calibrate(&trials, target, options).unwrap();
            if c.interval.contains(root) {
                covered += 1;
            }
            if c.fit.model == Model::Quadratic {
                quadratic += 1;
            }
            estimates.push(c.estimate);
        }
        estimates.sort_by(f64::total_cmp);
        (
            covered as f64 / repetitions as f64,
            estimates[estimates.len() / 2],
            quadratic,
        )
    }

    #[test]
    fn fieller_interval_covers_the_paper_root_at_95_percent() {
        // y = 20.1 + 196 x + N(0, 0.9²) over μ_roll 0–0.05 (the paper's 20.1° → 29.9°, §3.2),
        // target 23.7°, true root 3.6/196 = 0.018367; 6 points × 5 repeats, 400 repetitions.
        // With 400 trials the binomial SD of a 95 % rate is 1.1 %, so [0.90, 0.99] is > 4 SD wide.
        let design = propose_design(0.0..=0.05, 6, 5).unwrap();
        let linear = CalibrationOptions {
            model: ModelChoice::Linear,
            ..Default::default()
        };
        let (rate, median, _) = coverage(
            paper_line,
            PAPER_ROOT,
            Target::Value(23.7),
            &design,
            &linear,
            400,
        );
        println!("linear, exact target: coverage {rate:.4}, median estimate {median:.5}");
        assert!((0.90..=0.99).contains(&rate), "coverage {rate}");
        assert!((median - PAPER_ROOT).abs() < 5e-4, "median {median}");
        // With the automatic choice, the quadratic is picked about α = 5 % of the time by chance.
        let (rate, _, picked) = coverage(
            paper_line,
            PAPER_ROOT,
            Target::Value(23.7),
            &design,
            &CalibrationOptions::default(),
            400,
        );
        println!("automatic, exact target: coverage {rate:.4}, quadratic picked {picked}/400");
        assert!((0.90..=0.99).contains(&rate), "coverage {rate}");
        assert!(picked < 40, "quadratic chosen {picked} times out of 400");
    }

    #[test]
    fn measured_target_widens_the_interval_and_still_covers() {
        // The target is itself a mean of 6 runs with SD 0.7 (the paper's experiment, §3.2), drawn
        // afresh each repetition about the true 23.7.
        let design = propose_design(0.0..=0.05, 6, 5).unwrap();
        let options = CalibrationOptions {
            model: ModelChoice::Linear,
            ..Default::default()
        };
        let mut covered = 0;
        let repetitions = 400;
        let mut width_exact = 0.0;
        let mut width_measured = 0.0;
        for seed in 0..repetitions {
            let mut rng = Rng(0xAB5E_0000 + seed);
            let trials = simulate(&design, paper_line, PAPER_SD, &mut rng);
            let experiment: Vec<f64> = (0..6).map(|_| 23.7 + 0.7 * rng.normal()).collect();
            let target = Target::Measured(Summary::of(&experiment).unwrap());
            let c = calibrate(&trials, target, &options).unwrap();
            if c.interval.contains(PAPER_ROOT) {
                covered += 1;
            }
            let exact = calibrate(&trials, Target::Value(target.value()), &options).unwrap();
            let (wm, we) = (
                c.interval.bounded().unwrap().half_width(),
                exact.interval.bounded().unwrap().half_width(),
            );
            assert!(wm > we);
            // Welch–Satterthwaite lies between the smaller and the sum of the two df (28 and 5).
            assert!(
                (5.0..=33.0).contains(&c.degrees_of_freedom),
                "{}",
                c.degrees_of_freedom
            );
            width_measured += wm;
            width_exact += we;
        }
        let rate = covered as f64 / repetitions as f64;
        println!(
            "linear, measured target: coverage {rate:.4}, mean half-width {:.5} (exact target {:.5})",
            width_measured / repetitions as f64,
            width_exact / repetitions as f64
        );
        assert!((0.90..=0.99).contains(&rate), "coverage {rate}");
    }

    #[test]
    fn single_run_estimate_is_near_the_root_and_confirms() {
        let design = propose_design(0.0..=0.05, 6, 5).unwrap();
        let mut rng = Rng(2024);
        let trials = simulate(&design, paper_line, PAPER_SD, &mut rng);
        let c = calibrate(&trials, Target::Value(23.7), &CalibrationOptions::default()).unwrap();
        println!("{c}");
        let interval = c.interval.bounded().unwrap();
        assert!(interval.contains(c.estimate));
        // The half-width is about t·σ/(slope·√N)·(1 + …) ≈ 2.05·0.9/(196·√30) ≈ 0.0017.
        assert!(interval.half_width() < 0.004, "{interval:?}");
        assert!((c.estimate - PAPER_ROOT).abs() < 0.004, "{}", c.estimate);
        assert_eq!(c.observations, 30);
        // Confirmation runs at the estimate.
        let runs: Vec<f64> = (0..10)
            .map(|_| paper_line(c.estimate) + PAPER_SD * rng.normal())
            .collect();
        let confirmation = confirm(&runs, &Target::Value(23.7), 0.05).unwrap();
        assert!(confirmation.consistent, "{confirmation:?}");
        assert_eq!(confirmation.sample.n, 10);
        // Runs far off the target are not.
        let off: Vec<f64> = runs.iter().map(|y| y + 3.0).collect();
        assert!(
            !confirm(&off, &Target::Value(23.7), 0.05)
                .unwrap()
                .consistent
        );
        // Against the experiment's mean ± SD (Welch).
        let experiment = Target::Measured(Summary::new(24.1, 0.7, 6).unwrap());
        let welch = confirm(&runs, &experiment, 0.05).unwrap();
        assert_eq!(welch.test.kind, crate::stats::TTestKind::Welch);
    }

    #[test]
    fn quadratic_response_is_detected_inverted_and_covered() {
        // y = 20 + 100x + 3000x²: 20° at 0, 32.5° at 0.05; target 25° at
        // x = (−100 + √(100² + 4·3000·5)) / (2·3000) = 0.027429.
        let response = |x: f64| 20.0 + 100.0 * x + 3000.0 * x * x;
        let root = (-100.0 + (100.0f64 * 100.0 + 4.0 * 3000.0 * 5.0).sqrt()) / 6000.0;
        assert!((response(root) - 25.0).abs() < 1e-12);
        let design = propose_design(0.0..=0.05, 6, 6).unwrap();
        let quadratic = CalibrationOptions {
            model: ModelChoice::Quadratic,
            ..Default::default()
        };
        let (rate, median, _) = coverage(
            response,
            root,
            Target::Value(25.0),
            &design,
            &quadratic,
            400,
        );
        println!("quadratic: coverage {rate:.4}, median estimate {median:.5} (root {root:.5})");
        assert!((0.90..=0.99).contains(&rate), "coverage {rate}");
        assert!((median - root).abs() < 1e-3, "median {median}");
        // The automatic choice finds the curvature in most repetitions.
        let (rate, _, picked) = coverage(
            response,
            root,
            Target::Value(25.0),
            &design,
            &CalibrationOptions::default(),
            400,
        );
        println!("automatic on the quadratic: coverage {rate:.4}, quadratic picked {picked}/400");
        assert!(picked > 200, "quadratic picked {picked}/400");
        // A line forced onto it is biased and its coverage falls.
        let line = CalibrationOptions {
            model: ModelChoice::Linear,
            ..Default::default()
        };
        let (rate_line, median_line, _) =
            coverage(response, root, Target::Value(25.0), &design, &line, 400);
        println!("line on the quadratic: coverage {rate_line:.4}, median {median_line:.5}");
        assert!(rate_line < rate);
        // The quadratic interval's ends satisfy |ŷ − T| = t·se(ŷ).
        let mut rng = Rng(7);
        let trials = simulate(&design, response, PAPER_SD, &mut rng);
        let c = calibrate(&trials, Target::Value(25.0), &quadratic).unwrap();
        let t = t_quantile(0.975, c.degrees_of_freedom).unwrap();
        let interval = c.interval.bounded().unwrap();
        for x in [interval.lower, interval.upper] {
            let lhs = (c.fit.mean_at(x) - 25.0).abs();
            assert!((lhs - t * c.fit.standard_error_at(x)).abs() < 1e-8);
        }
        assert!(interval.contains(c.estimate));
    }

    #[test]
    fn unidentifiable_root_gives_an_unbounded_interval() {
        // Pure noise around a flat response: the slope is not significant, g ≥ 1.
        let design = propose_design(0.0..=0.05, 3, 2).unwrap();
        let ys = [20.0, 21.0, 20.6, 20.2, 20.4, 20.9];
        let trials: Vec<Trial> = design
            .runs()
            .into_iter()
            .zip(ys)
            .map(|(x, y)| Trial::new(x, y))
            .collect();
        let options = CalibrationOptions {
            model: ModelChoice::Linear,
            ..Default::default()
        };
        let c = calibrate(&trials, Target::Value(20.5), &options).unwrap();
        assert!(c.g >= 1.0, "g = {}", c.g);
        assert!(c.interval.bounded().is_none(), "{:?}", c.interval);
        assert!(c.interval.contains(c.estimate));
    }

    #[test]
    fn refuses_bad_input() {
        let t = |x, y| Trial::new(x, y);
        let line = CalibrationOptions {
            model: ModelChoice::Linear,
            ..Default::default()
        };
        assert!(matches!(
            calibrate(
                &[t(0.0, 1.0), t(0.0, 2.0), t(0.0, 3.0)],
                Target::Value(2.0),
                &line
            ),
            Err(CalibrationError::TooFewDesignPoints { distinct: 1, .. })
        ));
        assert!(matches!(
            calibrate(&[t(0.0, 1.0), t(1.0, 2.0)], Target::Value(2.0), &line),
            Err(CalibrationError::TooFewRuns { .. })
        ));
        assert!(matches!(
            calibrate(
                &[t(0.0, 1.0), t(1.0, f64::NAN), t(2.0, 3.0)],
                Target::Value(2.0),
                &line
            ),
            Err(CalibrationError::NonFinite { index: 1, .. })
        ));
        let flat = [t(0.0, 1.0), t(1.0, 1.0), t(2.0, 1.0), t(0.0, 1.0)];
        assert!(matches!(
            calibrate(&flat, Target::Value(2.0), &line),
            Err(CalibrationError::FlatResponse { .. })
        ));
        let no_repeat = [t(0.0, 1.0), t(1.0, 2.0), t(2.0, 3.1)];
        assert!(matches!(
            PolynomialFit::fit(&no_repeat, Model::Linear, Weighting::InverseVariance),
            Err(CalibrationError::NoVarianceAt { .. })
        ));
        // A downward parabola that never reaches the target.
        let cap: Vec<Trial> = [0.0, 0.5, 1.0, 0.0, 0.5, 1.0]
            .iter()
            .zip([0.0, 1.0, 0.0, 0.1, 1.1, 0.1])
            .map(|(&x, y)| t(x, y))
            .collect();
        let quadratic = CalibrationOptions {
            model: ModelChoice::Quadratic,
            ..Default::default()
        };
        assert!(matches!(
            calibrate(&cap, Target::Value(5.0), &quadratic),
            Err(CalibrationError::NoRoot { .. })
        ));
        assert!(matches!(
            calibrate(&cap, Target::Value(0.6), &quadratic),
            Err(CalibrationError::AmbiguousRoot(..))
        ));
        let bad_level = CalibrationOptions {
            confidence: 1.5,
            ..Default::default()
        };
        assert!(matches!(
            calibrate(&cap, Target::Value(0.6), &bad_level),
            Err(CalibrationError::InvalidLevel(_))
        ));
        assert!(confirm(&[1.0], &Target::Value(1.0), 0.05).is_err());
    }

    #[test]
    fn inverse_variance_weights_agree_with_equal_weights_for_equal_scatter() {
        // The same SD at every point makes every weight equal: the same fit.
        let xs = [0.0, 0.5, 1.0];
        let mut trials = Vec::new();
        for &x in &xs {
            for e in [-1.0, 0.0, 1.0] {
                trials.push(Trial::new(x, 2.0 + 3.0 * x + e));
            }
        }
        let equal = PolynomialFit::fit(&trials, Model::Linear, Weighting::Equal).unwrap();
        let inverse =
            PolynomialFit::fit(&trials, Model::Linear, Weighting::InverseVariance).unwrap();
        for (a, b) in equal.coefficients.iter().zip(&inverse.coefficients) {
            assert!((a.value - b.value).abs() < 1e-12);
            assert!((a.standard_error - b.standard_error).abs() < 1e-12);
        }
        assert!((equal.coefficients[1].value - 3.0).abs() < 1e-12);
    }
}
