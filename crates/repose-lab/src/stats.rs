//! Sample statistics and t-tests from summaries (mean, standard deviation, count).
//!
//! Everything here works from a [`Summary`] — the mean x̄, the sample standard deviation s and the
//! number of values n — so that published data given only as "mean ± SD, n repeats" can be
//! tested against simulated samples as easily as two raw samples. [`Sample::of`] summarises a
//! slice of values.
//!
//! # Formulas
//!
//! For a sample x₁ … xₙ (any textbook; e.g. Montgomery & Runger, *Applied Statistics and
//! Probability for Engineers*, 7th ed., §6.1, §8.2, §10.2–10.3, or NIST/SEMATECH *e-Handbook of
//! Statistical Methods*, §1.3.5.3 "Two-sample t-test for equal means"):
//!
//! - mean x̄ = Σ xᵢ / n; sample SD s = √(Σ (xᵢ − x̄)² / (n − 1));
//! - coefficient of variation CV = s / |x̄|; standard error of the mean SE = s / √n;
//! - confidence interval of the mean at level 1 − α: x̄ ± t₁₋α/₂,ₙ₋₁ · s / √n, with t the Student t
//!   quantile (95 %: α = 0.05).
//!
//! Two samples a and b, difference d = x̄_a − x̄_b:
//!
//! - **Student's (pooled) t-test**, the test the paper reports (§3.2, "Student t-tests with a 95%
//!   confidence level"), assumes equal variances:
//!   s_p² = ((n_a − 1) s_a² + (n_b − 1) s_b²) / (n_a + n_b − 2),
//!   t = d / (s_p √(1/n_a + 1/n_b)), ν = n_a + n_b − 2.
//! - **Welch's t-test** (Welch 1947, *Biometrika* 34, 28–35) drops that assumption:
//!   v_a = s_a² / n_a, v_b = s_b² / n_b, t = d / √(v_a + v_b), and the Welch–Satterthwaite
//!   degrees of freedom (Satterthwaite 1946, *Biometrics Bulletin* 2, 110–114)
//!   ν = (v_a + v_b)² / (v_a² / (n_a − 1) + v_b² / (n_b − 1)), not an integer in general.
//!   It is the safer default when, as here, a simulation's scatter need not equal an experiment's.
//! - **One-sample t-test** against a fixed value μ₀: t = (x̄ − μ₀) / (s / √n), ν = n − 1.
//!
//! The two-sided p-value is p = 2 · P(T_ν > |t|), from the Student t distribution with ν degrees
//! of freedom (statrs' `StudentsT`, which takes a non-integer ν).

use statrs::distribution::{ContinuousCDF, StudentsT};
use thiserror::Error;

/// Why a statistic could not be computed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum StatsError {
    /// Fewer values than the statistic needs.
    #[error("{what}: {n} value(s), at least {needed} are needed")]
    TooFew {
        /// What was being computed
        what: &'static str,
        /// How many values there were
        n: usize,
        /// How many are needed
        needed: usize,
    },
    /// An input was NaN or infinite.
    #[error("{what} is not a finite number ({value})")]
    NonFinite {
        /// Which input
        what: &'static str,
        /// Its value
        value: f64,
    },
    /// A standard deviation was negative.
    #[error("the standard deviation {0} is negative")]
    NegativeStandardDeviation(f64),
    /// Every value is the same in both samples (or in the one sample), so t is undefined.
    #[error("{0}: zero variance, so the t statistic is undefined (every value is the same)")]
    ZeroVariance(&'static str),
    /// A confidence level or significance level outside (0, 1).
    #[error("the level {0} is not strictly between 0 and 1")]
    InvalidLevel(f64),
    /// The t distribution could not be built (degrees of freedom not positive).
    #[error("Student's t distribution with {0} degrees of freedom: {1}")]
    Distribution(f64, String),
}

fn finite(what: &'static str, value: f64) -> Result<f64, StatsError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(StatsError::NonFinite { what, value })
    }
}

/// Student's t distribution with `df` degrees of freedom (location 0, scale 1).
pub(crate) fn students_t(df: f64) -> Result<StudentsT, StatsError> {
    StudentsT::new(0.0, 1.0, df).map_err(|e| StatsError::Distribution(df, e.to_string()))
}

/// The quantile t_{q,ν} of Student's t distribution, for `q` strictly between 0 and 1.
pub fn t_quantile(q: f64, df: f64) -> Result<f64, StatsError> {
    if !(q > 0.0 && q < 1.0) {
        return Err(StatsError::InvalidLevel(q));
    }
    Ok(students_t(df)?.inverse_cdf(q))
}

/// The two-sided p-value 2 · P(T_ν > |t|).
pub fn two_sided_p(t: f64, df: f64) -> Result<f64, StatsError> {
    finite("the t statistic", t)?;
    Ok((2.0 * students_t(df)?.sf(t.abs())).min(1.0))
}

/// Mean, sample standard deviation and number of values: all a t-test needs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    /// Number of values n (at least 2)
    pub n: usize,
    /// Mean x̄ [unit of the values]
    pub mean: f64,
    /// Sample standard deviation s, divisor n − 1 [unit of the values]
    pub sd: f64,
}

impl Summary {
    /// A summary given as mean ± SD with n values, as published data are.
    ///
    /// Errors: n < 2, a non-finite mean or SD, a negative SD.
    pub fn new(mean: f64, sd: f64, n: usize) -> Result<Summary, StatsError> {
        if n < 2 {
            return Err(StatsError::TooFew {
                what: "a summary with a standard deviation",
                n,
                needed: 2,
            });
        }
        finite("the mean", mean)?;
        finite("the standard deviation", sd)?;
        if sd < 0.0 {
            return Err(StatsError::NegativeStandardDeviation(sd));
        }
        Ok(Summary { n, mean, sd })
    }

    /// The summary of a slice of values (n ≥ 2, all finite).
    pub fn of(values: &[f64]) -> Result<Summary, StatsError> {
        Sample::of(values).map(|s| s.summary())
    }

    /// Variance s² [unit²].
    pub fn variance(&self) -> f64 {
        self.sd * self.sd
    }

    /// Standard error of the mean, s / √n [unit].
    pub fn standard_error(&self) -> f64 {
        self.sd / (self.n as f64).sqrt()
    }

    /// Coefficient of variation s / |x̄| [-]; infinite for a zero mean.
    pub fn coefficient_of_variation(&self) -> f64 {
        self.sd / self.mean.abs()
    }

    /// Confidence interval of the mean at `level` (0.95 for 95 %): x̄ ± t_{(1+level)/2, n−1} s/√n.
    pub fn confidence_interval(&self, level: f64) -> Result<Interval, StatsError> {
        if !(level > 0.0 && level < 1.0) {
            return Err(StatsError::InvalidLevel(level));
        }
        let t = t_quantile(0.5 * (1.0 + level), (self.n - 1) as f64)?;
        let half = t * self.standard_error();
        Ok(Interval {
            lower: self.mean - half,
            upper: self.mean + half,
        })
    }
}

/// A closed interval [lower, upper].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    /// Lower end [unit of the values]
    pub lower: f64,
    /// Upper end [unit of the values]
    pub upper: f64,
}

impl Interval {
    /// Half the width, (upper − lower) / 2.
    pub fn half_width(&self) -> f64 {
        0.5 * (self.upper - self.lower)
    }

    /// The middle, (lower + upper) / 2.
    pub fn centre(&self) -> f64 {
        0.5 * (self.lower + self.upper)
    }

    /// Whether `x` lies in the interval, ends included.
    pub fn contains(&self, x: f64) -> bool {
        self.lower <= x && x <= self.upper
    }
}

/// Descriptive statistics of a sample: its [`Summary`] and what follows from it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Number of values n
    pub n: usize,
    /// Mean x̄ [unit of the values]
    pub mean: f64,
    /// Sample standard deviation s (divisor n − 1) [unit of the values]
    pub sd: f64,
    /// Coefficient of variation s / |x̄| [-]
    pub coefficient_of_variation: f64,
    /// Standard error of the mean s / √n [unit of the values]
    pub standard_error: f64,
    /// 95 % confidence interval of the mean, x̄ ± t_{0.975, n−1} s/√n [unit of the values]
    pub confidence_95: Interval,
}

impl Sample {
    /// Summarises `values`: n ≥ 2, every value finite.
    pub fn of(values: &[f64]) -> Result<Sample, StatsError> {
        if values.len() < 2 {
            return Err(StatsError::TooFew {
                what: "a sample's standard deviation",
                n: values.len(),
                needed: 2,
            });
        }
        for &v in values {
            finite("a value of the sample", v)?;
        }
        let n = values.len();
        let mean = values.iter().sum::<f64>() / n as f64;
        let ss: f64 = values.iter().map(|v| (v - mean) * (v - mean)).sum();
        let sd = (ss / (n - 1) as f64).sqrt();
        Sample::from_summary(Summary::new(mean, sd, n)?)
    }

    /// The descriptive statistics of a summary.
    pub fn from_summary(summary: Summary) -> Result<Sample, StatsError> {
        Ok(Sample {
            n: summary.n,
            mean: summary.mean,
            sd: summary.sd,
            coefficient_of_variation: summary.coefficient_of_variation(),
            standard_error: summary.standard_error(),
            confidence_95: summary.confidence_interval(0.95)?,
        })
    }

    /// The (mean, SD, n) summary, for the t-tests.
    pub fn summary(&self) -> Summary {
        Summary {
            n: self.n,
            mean: self.mean,
            sd: self.sd,
        }
    }
}

/// Which t-test produced a [`TTest`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TTestKind {
    /// Welch's unequal-variance two-sample test
    Welch,
    /// Student's pooled-variance two-sample test
    Student,
    /// One sample against a fixed value
    OneSample,
}

/// The result of a t-test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TTest {
    /// Which test
    pub kind: TTestKind,
    /// The t statistic [-]
    pub t: f64,
    /// Degrees of freedom ν (Welch: not an integer in general) [-]
    pub df: f64,
    /// Two-sided p-value, 2 · P(T_ν > |t|) [-]
    pub p_two_sided: f64,
    /// The difference tested: x̄_a − x̄_b, or x̄ − μ₀ [unit of the values]
    pub difference: f64,
    /// Standard error of that difference [unit of the values]
    pub standard_error: f64,
}

impl TTest {
    /// Whether the difference is significant at level `alpha` (two-sided): p < alpha.
    pub fn significant(&self, alpha: f64) -> bool {
        self.p_two_sided < alpha
    }

    fn new(
        kind: TTestKind,
        difference: f64,
        standard_error: f64,
        df: f64,
    ) -> Result<TTest, StatsError> {
        let t = difference / standard_error;
        Ok(TTest {
            kind,
            t,
            df,
            p_two_sided: two_sided_p(t, df)?,
            difference,
            standard_error,
        })
    }
}

/// Welch's two-sample t-test of x̄_a = x̄_b from summaries, with the Welch–Satterthwaite degrees of
/// freedom (formulas in the module documentation).
///
/// Errors: zero variance in both samples (one zero variance is allowed: ν becomes n − 1 of the
/// other sample).
pub fn welch_t_test(a: &Summary, b: &Summary) -> Result<TTest, StatsError> {
    let (a, b) = (checked(a)?, checked(b)?);
    let va = a.variance() / a.n as f64;
    let vb = b.variance() / b.n as f64;
    if va + vb == 0.0 {
        return Err(StatsError::ZeroVariance("Welch's t-test"));
    }
    let df = (va + vb).powi(2) / (va * va / (a.n - 1) as f64 + vb * vb / (b.n - 1) as f64);
    TTest::new(TTestKind::Welch, a.mean - b.mean, (va + vb).sqrt(), df)
}

/// Student's pooled-variance two-sample t-test of x̄_a = x̄_b from summaries, ν = n_a + n_b − 2: the
/// test the paper used (§3.2).
pub fn student_t_test(a: &Summary, b: &Summary) -> Result<TTest, StatsError> {
    let (a, b) = (checked(a)?, checked(b)?);
    let df = (a.n + b.n - 2) as f64;
    let pooled = ((a.n - 1) as f64 * a.variance() + (b.n - 1) as f64 * b.variance()) / df;
    if pooled == 0.0 {
        return Err(StatsError::ZeroVariance("Student's t-test"));
    }
    let se = (pooled * (1.0 / a.n as f64 + 1.0 / b.n as f64)).sqrt();
    TTest::new(TTestKind::Student, a.mean - b.mean, se, df)
}

/// One-sample t-test of x̄ = `value`, ν = n − 1.
pub fn one_sample_t_test(sample: &Summary, value: f64) -> Result<TTest, StatsError> {
    let sample = checked(sample)?;
    finite("the value tested against", value)?;
    if sample.sd == 0.0 {
        return Err(StatsError::ZeroVariance("the one-sample t-test"));
    }
    TTest::new(
        TTestKind::OneSample,
        sample.mean - value,
        sample.standard_error(),
        (sample.n - 1) as f64,
    )
}

/// Re-checks a summary built by hand (its fields are public).
fn checked(s: &Summary) -> Result<Summary, StatsError> {
    Summary::new(s.mean, s.sd, s.n)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    // Student's sleep data (Cushny & Peebles 1905, used by "Student" 1908; R's `sleep` data set):
    // extra hours of sleep under two drugs, ten patients each.
    const SLEEP_1: [f64; 10] = [0.7, -1.6, -0.2, -1.2, -0.1, 3.4, 3.7, 0.8, 0.0, 2.0];
    const SLEEP_2: [f64; 10] = [1.9, 0.8, 1.1, 0.1, -0.1, 4.4, 5.5, 1.6, 4.6, 3.4];

    // The two samples of the first example in Wikipedia's "Welch's t-test" article.
    const WIKI_A1: [f64; 15] = [
        27.5, 21.0, 19.0, 23.6, 17.0, 17.9, 16.9, 20.1, 21.9, 22.6, 23.1, 19.6, 19.0, 21.7, 21.4,
    ];
    const WIKI_A2: [f64; 15] = [
        27.1, 22.0, 20.8, 23.4, 23.4, 23.5, 25.8, 22.0, 24.8, 20.2, 21.9, 22.1, 22.9, 20.5, 24.4,
    ];

    #[test]
    fn sample_of_the_sleep_data() {
        // python3 -c "import numpy as np; g=[0.7,-1.6,-0.2,-1.2,-0.1,3.4,3.7,0.8,0.0,2.0];
        //   print(np.mean(g), np.std(g, ddof=1))"                      (numpy 2.4.6)
        // -> 0.75 1.7890096577591623
        // python3 -c "from scipy import stats; import numpy as np; g=[...];
        //   print(stats.t.interval(0.95, 9, loc=np.mean(g), scale=stats.sem(g)))" (scipy 1.17.1)
        // -> (-0.5297804135262318, 2.0297804135262316)
        let s = Sample::of(&SLEEP_1).unwrap();
        assert_eq!(s.n, 10);
        assert!(close(s.mean, 0.75, 1e-12));
        assert!(close(s.sd, 1.7890096577591623, 1e-12));
        assert!(close(
            s.standard_error,
            1.7890096577591623 / 10f64.sqrt(),
            1e-12
        ));
        assert!(close(
            s.coefficient_of_variation,
            1.7890096577591623 / 0.75,
            1e-12
        ));
        assert!(close(s.confidence_95.lower, -0.5297804135262318, 1e-9));
        assert!(close(s.confidence_95.upper, 2.0297804135262316, 1e-9));
        assert_eq!(s.summary(), Summary::of(&SLEEP_1).unwrap());
    }

    #[test]
    fn confidence_half_width_for_five_values_of_unit_sd() {
        // t_{0.975,4} = 2.776445 (tables, e.g. NIST e-Handbook §1.3.6.7.2); more digits from
        // python3 -c "from scipy import stats; print(repr(stats.t.ppf(0.975, 4)))" (scipy 1.17.1)
        // -> 2.7764451051977934, and the half-width is t / √5 = 1.241663998203764.
        assert!(close(
            t_quantile(0.975, 4.0).unwrap(),
            2.7764451051977934,
            1e-9
        ));
        let ci = Summary::new(10.0, 1.0, 5)
            .unwrap()
            .confidence_interval(0.95)
            .unwrap();
        assert!(close(ci.half_width(), 1.241663998203764, 1e-9));
        assert!(close(ci.half_width(), 2.776445 / 5f64.sqrt(), 1e-6));
        assert!(close(ci.centre(), 10.0, 1e-12));
        assert!(ci.contains(10.0) && !ci.contains(11.25));
    }

    #[test]
    fn paper_metal_base_at_105_mm_experiment_against_simulation() {
        // The paper's §3.2: experiment 24.1° ± 0.7° (n = 6, §2.2), simulation 23.7° ± 0.9°;
        // the simulation's n is "5–10" (§2.3.2), taken here as 5.
        // python3 -c "from scipy import stats;
        //   print(stats.ttest_ind_from_stats(24.1, 0.7, 6, 23.7, 0.9, 5, equal_var=False));
        //   print(stats.ttest_ind_from_stats(24.1, 0.7, 6, 23.7, 0.9, 5, equal_var=True))"
        //   (scipy 1.17.1)
        // -> statistic=0.8103300234608314, pvalue=0.44263432442160816
        // -> statistic=0.8307864365836644, pvalue=0.4275832095982717
        // Welch df by hand: v1 = 0.7²/6, v2 = 0.9²/5, (v1+v2)²/(v1²/5 + v2²/4) = 7.5204914572015635
        let experiment = Summary::new(24.1, 0.7, 6).unwrap();
        let simulation = Summary::new(23.7, 0.9, 5).unwrap();
        let welch = welch_t_test(&experiment, &simulation).unwrap();
        assert_eq!(welch.kind, TTestKind::Welch);
        assert!(close(welch.t, 0.8103300234608314, 1e-10));
        assert!(close(welch.df, 7.5204914572015635, 1e-10));
        assert!(close(welch.p_two_sided, 0.44263432442160816, 1e-8));
        assert!(!welch.significant(0.05));
        let student = student_t_test(&experiment, &simulation).unwrap();
        assert_eq!(student.df, 9.0);
        assert!(close(student.t, 0.8307864365836644, 1e-10));
        assert!(close(student.p_two_sided, 0.4275832095982717, 1e-8));
        assert!(!student.significant(0.05));
        assert!(close(student.difference, 0.4, 1e-12));
    }

    #[test]
    fn sleep_data_textbook_case() {
        // R: t.test(extra ~ group, data = sleep) prints "t = -1.8608, df = 17.776,
        // p-value = 0.07939" (R's ?sleep example). Full digits:
        // python3 -c "from scipy import stats; r = stats.ttest_ind(g1, g2, equal_var=False);
        //   print(r, r.df); print(stats.ttest_ind(g1, g2, equal_var=True))" (scipy 1.17.1)
        // -> statistic=-1.8608134674868526, pvalue=0.0793941401873583, df=17.776473516178488
        // -> statistic=-1.8608134674868524, pvalue=0.07918671421593822, df=18.0
        // and stats.ttest_1samp(g1, 0.0) -> statistic=1.3257101407138212,
        //   pvalue=0.21759778006844888, df=9
        let a = Summary::of(&SLEEP_1).unwrap();
        let b = Summary::of(&SLEEP_2).unwrap();
        let welch = welch_t_test(&a, &b).unwrap();
        assert!(close(welch.t, -1.8608134674868526, 1e-10));
        assert!(close(welch.df, 17.776473516178488, 1e-9));
        assert!(close(welch.p_two_sided, 0.0793941401873583, 1e-8));
        assert!(welch.significant(0.1) && !welch.significant(0.05));
        let student = student_t_test(&a, &b).unwrap();
        assert!(close(student.t, -1.8608134674868524, 1e-10));
        assert_eq!(student.df, 18.0);
        assert!(close(student.p_two_sided, 0.07918671421593822, 1e-8));
        let one = one_sample_t_test(&a, 0.0).unwrap();
        assert_eq!(one.kind, TTestKind::OneSample);
        assert_eq!(one.df, 9.0);
        assert!(close(one.t, 1.3257101407138212, 1e-10));
        assert!(close(one.p_two_sided, 0.21759778006844888, 1e-8));
    }

    #[test]
    fn wikipedia_welch_example() {
        // The data of the first example in Wikipedia's "Welch's t-test" article (A1, A2, equal n,
        // unequal variances); the reference values are scipy's, not the article's:
        // python3 -c "from scipy import stats; r = stats.ttest_ind(a1, a2, equal_var=False);
        //   print(r, r.df)"                                             (scipy 1.17.1)
        // -> statistic=-2.455356398286006, pvalue=0.021378001462866992, df=24.988529290231416
        // equal_var=True -> pvalue=0.020544522734125926, df=28.0
        let a = Summary::of(&WIKI_A1).unwrap();
        let b = Summary::of(&WIKI_A2).unwrap();
        let welch = welch_t_test(&a, &b).unwrap();
        assert!(close(welch.t, -2.455356398286006, 1e-10));
        assert!(close(welch.df, 24.988529290231416, 1e-9));
        assert!(close(welch.p_two_sided, 0.021378001462866992, 1e-8));
        assert!(welch.significant(0.05));
        let student = student_t_test(&a, &b).unwrap();
        assert!(close(student.p_two_sided, 0.020544522734125926, 1e-8));
    }

    #[test]
    fn one_zero_variance_is_allowed_in_welch() {
        // v_b = 0 leaves ν = n_a − 1 and t = d / (s_a/√n_a), the one-sample test against x̄_b.
        let a = Summary::of(&SLEEP_1).unwrap();
        let b = Summary::new(0.0, 0.0, 4).unwrap();
        let welch = welch_t_test(&a, &b).unwrap();
        let one = one_sample_t_test(&a, 0.0).unwrap();
        assert!(close(welch.df, 9.0, 1e-12));
        assert!(close(welch.p_two_sided, one.p_two_sided, 1e-12));
    }

    #[test]
    fn refuses_bad_input() {
        assert!(matches!(
            Sample::of(&[1.0]),
            Err(StatsError::TooFew { n: 1, .. })
        ));
        assert!(matches!(
            Summary::new(1.0, 1.0, 1),
            Err(StatsError::TooFew { .. })
        ));
        assert!(matches!(
            Sample::of(&[1.0, f64::NAN]),
            Err(StatsError::NonFinite { .. })
        ));
        assert!(matches!(
            Summary::new(f64::INFINITY, 1.0, 3),
            Err(StatsError::NonFinite { .. })
        ));
        assert!(matches!(
            Summary::new(1.0, -1.0, 3),
            Err(StatsError::NegativeStandardDeviation(_))
        ));
        let flat = Summary::of(&[2.0, 2.0, 2.0]).unwrap();
        let flat2 = Summary::new(3.0, 0.0, 5).unwrap();
        assert!(matches!(
            welch_t_test(&flat, &flat2),
            Err(StatsError::ZeroVariance(_))
        ));
        assert!(matches!(
            student_t_test(&flat, &flat2),
            Err(StatsError::ZeroVariance(_))
        ));
        assert!(matches!(
            one_sample_t_test(&flat, 1.0),
            Err(StatsError::ZeroVariance(_))
        ));
        // A hand-built summary with n = 1 is caught by the tests too.
        let bad = Summary {
            n: 1,
            mean: 0.0,
            sd: 1.0,
        };
        assert!(welch_t_test(&bad, &flat2).is_err());
        assert!(matches!(
            flat2.confidence_interval(1.0),
            Err(StatsError::InvalidLevel(_))
        ));
        assert!(matches!(
            t_quantile(f64::NAN, 3.0),
            Err(StatsError::InvalidLevel(_))
        ));
    }
}
