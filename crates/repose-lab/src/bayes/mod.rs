//! Bayesian calibration of several parameters against several tests at once.
//!
//! The problem: parameters θ (two to four friction and restitution coefficients) within ranges,
//! and targets — each a test with its own base case and response (an angle, a discharge rate)
//! and a measured mean with its uncertainty. Every simulation costs minutes and returns its
//! response with scatter. The method, each part in its own file with its sources:
//!
//! 1. a seeded maximin Latin hypercube over the ranges ([`design`]);
//! 2. a Gaussian process per target's mean response, its run-to-run scatter fitted as a noise
//!    variance ([`surrogate`]);
//! 3. the posterior over θ from the targets' means and uncertainties, the surrogates' own
//!    variance and the scatter, sampled by sequential Monte Carlo on the surrogates
//!    ([`posterior`]); failed runs (a jam, an unstable run, no response) multiply it by an
//!    estimated probability that the test gives a value ([`feasibility`]);
//! 4. rounds of runs, several points per round for `--jobs` and a cluster, where they most
//!    reduce the surrogates' variance where the posterior is ([`acquisition`]);
//! 5. a stop at the budget, or when the posterior stops changing: every parameter's mean has
//!    moved by less than [`Settings::change`] of its SD and its 95 % interval's width by less
//!    than that fraction, between two rounds;
//! 6. the summaries: mean, median, 95 % interval, correlations, principal axes and, in words,
//!    which parameters the tests identify ([`posterior::Identified`]) and which pairs lie on a
//!    ridge.
//!
//! [`Calibrator`] is the loop as an "ask and tell" object: it proposes points, is told what each
//! target's run returned (or that it failed), and proposes again until it stops. Everything is a
//! deterministic function of the seed and the responses, so a resumed calibration proposes the
//! same points again and finds their runs done.

pub mod acquisition;
pub mod design;
pub mod feasibility;
pub mod plots;
pub mod posterior;
pub mod surrogate;

use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;
use thiserror::Error;

use feasibility::Feasibility;
use posterior::{Identified, Summary};
use surrogate::{GaussianProcess, Hyperparameters};

/// Why a calibration could not be made.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum BayesError {
    /// The problem or the settings cannot be calibrated.
    #[error("{0}")]
    Invalid(String),
    /// A surrogate could not be fitted.
    #[error("surrogate: {0}")]
    Surrogate(String),
    /// The stop flag was raised (a signal) while the surrogates were fitted or the posterior
    /// sampled; nothing of the round is kept, and the same evaluations give the same round again.
    #[error("stopped while the surrogates were fitted or the posterior sampled")]
    Stopped,
    /// A target has too few responses.
    #[error(
        "target '{target}': {responses} run(s) gave a response; at least 3 are needed for its surrogate"
    )]
    TooFewResponses {
        /// The target
        target: String,
        /// Runs with a response
        responses: usize,
    },
}

/// A calibrated parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// Name
    pub name: String,
    /// Lower end of its range [unit of the parameter]
    pub lower: f64,
    /// Upper end of its range [unit of the parameter]
    pub upper: f64,
}

/// What is known of a target's measured value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Uncertainty {
    /// A mean of `n` measurements with sample SD `sd` [unit of the response]
    Measured {
        /// Sample SD [unit of the response]
        sd: f64,
        /// Number of measurements (at least 2)
        n: usize,
    },
    /// An "about" value: the half-width of a 95 % range [unit of the response]
    Tolerance(f64),
}

impl Uncertainty {
    /// The variance of the measured mean as the likelihood uses it: SD²/n, or
    /// (tolerance/1.96)² [unit of the response²].
    pub fn variance(&self) -> f64 {
        match *self {
            Uncertainty::Measured { sd, n } => sd * sd / n as f64,
            Uncertainty::Tolerance(t) => (t / 1.96).powi(2),
        }
    }
}

/// A target: a test's measured mean response.
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    /// Name
    pub name: String,
    /// Measured mean [unit of the response]
    pub mean: f64,
    /// Its uncertainty
    pub uncertainty: Uncertainty,
}

impl Target {
    /// log-likelihood of the predicted mean `mu` with prediction variance `v` (see
    /// [`posterior`]), up to a constant.
    pub fn log_likelihood(&self, mu: f64, v: f64) -> f64 {
        let s2 = self.uncertainty.variance() + v;
        let r2 = (self.mean - mu).powi(2) / s2;
        match self.uncertainty {
            Uncertainty::Measured { n, .. } => {
                let nu = (n as f64 - 1.0).max(1.0);
                -0.5 * s2.ln() - 0.5 * (nu + 1.0) * (1.0 + r2 / nu).ln()
            }
            Uncertainty::Tolerance(_) => -0.5 * s2.ln() - 0.5 * r2,
        }
    }
}

/// The parameters and the targets.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    /// Parameters and their ranges
    pub parameters: Vec<Parameter>,
    /// Targets
    pub targets: Vec<Target>,
}

/// The most particles the sampler takes. Its first particles are a maximin Latin hypercube
/// ([`design::latin_hypercube`]), which compares every pair of them, so its time grows as the
/// square of their number: 10 000 take seconds a round, a million would take hours (and 10¹² more
/// memory than a machine has). Beyond some thousands the posterior's summaries change by less
/// than the surrogates' own uncertainty, so more buys nothing.
pub const MAX_PARTICLES: usize = 10_000;
/// The fewest particles the sampler takes.
pub const MIN_PARTICLES: usize = 100;
/// The most parameters calibrated at once.
pub const MAX_PARAMETERS: usize = 6;

/// How to calibrate.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// Simulations at most, confirmations included (one point costs one run of every target)
    pub budget: usize,
    /// Seed of the design, the sampler and the candidates
    pub seed: u64,
    /// Points of the first design [default: 3d + 2]
    pub first_design: Option<usize>,
    /// Points per round (≥ 1; `--jobs` or more keeps every job busy)
    pub batch: usize,
    /// Runs of every target at the posterior mean to confirm it, reserved from the budget
    pub confirm_repeats: usize,
    /// Particles of the sampler
    pub particles: usize,
    /// Stop when every mean moves by less than this fraction of its SD and every interval's
    /// width by less than this fraction of itself between rounds [-]
    pub change: f64,
}

impl Default for Settings {
    /// 60 simulations, seed 1, a batch of 4, 3 confirmation runs per target, 1000 particles, stop
    /// at changes under 10 %.
    fn default() -> Self {
        Settings {
            budget: 60,
            seed: 1,
            first_design: None,
            batch: 4,
            confirm_repeats: 3,
            particles: 1000,
            change: 0.1,
        }
    }
}

/// One point's runs: the parameters and every target's response (None: the run failed).
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// The parameters [unit of each]
    pub point: Vec<f64>,
    /// Per target, the response [unit of the response], or None for a failed run
    pub responses: Vec<Option<f64>>,
}

/// What the calibrator says next.
#[derive(Debug, Clone, PartialEq)]
pub enum Decision {
    /// Run these points (every target at each) [unit of each parameter]
    Run(Vec<Vec<f64>>),
    /// Done
    Stop(StopReason),
}

/// Why the rounds stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    /// The budget (less the confirmation runs) cannot pay for another point
    Budget,
    /// The posterior stopped changing
    Converged,
}

impl StopReason {
    /// In words.
    pub fn words(self) -> &'static str {
        match self {
            StopReason::Budget => "the budget is spent",
            StopReason::Converged => "the posterior stopped changing",
        }
    }
}

/// A target's predicted mean response under the posterior.
#[derive(Debug, Clone, PartialEq)]
pub struct Prediction {
    /// Posterior mean of the mean response [unit of the response]
    pub mean: f64,
    /// 95 % band of the mean response: the posterior's spread and the surrogate's [unit of the
    /// response]
    pub band_95: (f64, f64),
    /// The surrogate's fitted run-to-run SD [unit of the response]
    pub scatter_sd: f64,
    /// Runs with a response
    pub responses: usize,
    /// Failed runs
    pub failures: usize,
}

/// The posterior after a round.
#[derive(Debug, Clone)]
pub struct Posterior {
    /// Equally weighted samples [unit of each parameter]
    pub samples: Vec<Vec<f64>>,
    /// Summaries
    pub summary: Summary,
    /// Per target
    pub predictions: Vec<Prediction>,
    /// The surrogates, one per target (over the parameters scaled to [0, 1])
    pub surrogates: Vec<GaussianProcess>,
    /// Failed-run factors, one per target
    pub feasibility: Vec<Feasibility>,
}

impl Posterior {
    /// Per parameter, how well the tests identify it.
    pub fn identified(&self) -> Vec<Identified> {
        self.summary
            .marginals
            .iter()
            .map(|m| Identified::of(m.width_ratio))
            .collect()
    }
}

/// A record of one round.
#[derive(Debug, Clone, PartialEq)]
pub struct RoundRecord {
    /// Points run in the round
    pub points: usize,
    /// Simulations so far
    pub simulations: usize,
    /// Posterior means after it [unit of each parameter]
    pub means: Vec<f64>,
    /// Posterior 95 % intervals after it [unit of each parameter]
    pub intervals: Vec<(f64, f64)>,
}

/// The calibration loop: ask for points, tell their responses.
#[derive(Debug, Clone)]
pub struct Calibrator {
    problem: Problem,
    settings: Settings,
    evaluations: Vec<Evaluation>,
    round: usize,
    posterior: Option<Posterior>,
    previous: Option<Summary>,
    hyperparameters: Vec<Option<Hyperparameters>>,
    rounds: Vec<RoundRecord>,
    stop: Option<Arc<AtomicUsize>>,
}

/// A standard normal deviate (Box–Muller).
pub fn standard_normal(rng: &mut Pcg64) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

impl Calibrator {
    /// Checks the problem and the settings.
    pub fn new(problem: Problem, settings: Settings) -> Result<Calibrator, BayesError> {
        let d = problem.parameters.len();
        let k = problem.targets.len();
        if d == 0 || d > MAX_PARAMETERS {
            return Err(BayesError::Invalid(format!(
                "{d} parameters; between 1 and {MAX_PARAMETERS} can be calibrated"
            )));
        }
        if k == 0 {
            return Err(BayesError::Invalid("no targets".into()));
        }
        for p in &problem.parameters {
            if !(p.lower.is_finite() && p.upper.is_finite() && p.lower < p.upper) {
                return Err(BayesError::Invalid(format!(
                    "parameter '{}': the range [{}, {}] is not an interval",
                    p.name, p.lower, p.upper
                )));
            }
        }
        for t in &problem.targets {
            let ok = t.mean.is_finite()
                && match t.uncertainty {
                    Uncertainty::Measured { sd, n } => sd.is_finite() && sd > 0.0 && n >= 2,
                    Uncertainty::Tolerance(v) => v.is_finite() && v > 0.0,
                };
            if !ok {
                return Err(BayesError::Invalid(format!(
                    "target '{}': a finite mean with sd > 0 and n ≥ 2, or a tolerance > 0, is needed",
                    t.name
                )));
            }
        }
        if settings.batch == 0 {
            return Err(BayesError::Invalid(
                "a batch of 0 points: a round needs at least one".into(),
            ));
        }
        if !(MIN_PARTICLES..=MAX_PARTICLES).contains(&settings.particles) {
            return Err(BayesError::Invalid(format!(
                "{} particles; the sampler takes {MIN_PARTICLES} to {MAX_PARTICLES}",
                settings.particles
            )));
        }
        let first = settings.first_design.unwrap_or(3 * d + 2);
        let need = (first + settings.confirm_repeats) * k;
        if first < 3 || settings.budget < need {
            return Err(BayesError::Invalid(format!(
                "a budget of {} simulations cannot pay for a first design of {first} points (at least 3) of {k} target(s) and {} confirmation run(s) per target: at least {need} are needed",
                settings.budget, settings.confirm_repeats
            )));
        }
        Ok(Calibrator {
            hyperparameters: vec![None; k],
            problem,
            settings,
            evaluations: Vec::new(),
            round: 0,
            posterior: None,
            previous: None,
            rounds: Vec::new(),
            stop: None,
        })
    }

    /// Makes the surrogate fits and the sampler end with [`BayesError::Stopped`] once `flag` is
    /// not 0 (a signal's number, as a stop handler sets it).
    pub fn set_stop(&mut self, flag: Arc<AtomicUsize>) {
        self.stop = Some(flag);
    }

    /// Whether the stop flag is raised.
    fn stopped(&self) -> bool {
        self.stop
            .as_ref()
            .is_some_and(|f| f.load(Ordering::Relaxed) != 0)
    }

    /// The problem.
    pub fn problem(&self) -> &Problem {
        &self.problem
    }

    /// The settings.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// Points of the first design.
    pub fn first_design_size(&self) -> usize {
        self.settings
            .first_design
            .unwrap_or(3 * self.problem.parameters.len() + 2)
    }

    /// The first design [unit of each parameter].
    pub fn first_design(&self) -> Vec<Vec<f64>> {
        let mut rng = self.rng(0);
        latin_points(self, &mut rng, self.first_design_size())
    }

    /// Every evaluation so far.
    pub fn evaluations(&self) -> &[Evaluation] {
        &self.evaluations
    }

    /// Simulations so far (failed runs included; confirmations not).
    pub fn simulations(&self) -> usize {
        self.evaluations.len() * self.problem.targets.len()
    }

    /// The simulations the confirmation will take.
    pub fn confirmation_simulations(&self) -> usize {
        self.settings.confirm_repeats * self.problem.targets.len()
    }

    /// The latest posterior.
    pub fn posterior(&self) -> Option<&Posterior> {
        self.posterior.as_ref()
    }

    /// The rounds so far.
    pub fn rounds(&self) -> &[RoundRecord] {
        &self.rounds
    }

    /// Adds the runs of a round.
    pub fn tell(&mut self, evaluations: Vec<Evaluation>) {
        self.evaluations.extend(evaluations);
    }

    fn rng(&self, round: usize) -> Pcg64 {
        Pcg64::seed_from_u64(
            self.settings
                .seed
                .wrapping_mul(0x9E37_79B9_7F4A_7C15)
                .wrapping_add(round as u64 * 7919 + 1),
        )
    }

    /// Scales a point to [0, 1]^d.
    pub fn unit(&self, point: &[f64]) -> Vec<f64> {
        point
            .iter()
            .zip(&self.problem.parameters)
            .map(|(x, p)| (x - p.lower) / (p.upper - p.lower))
            .collect()
    }

    /// A point of [0, 1]^d in the parameters' units.
    pub fn from_unit(&self, u: &[f64]) -> Vec<f64> {
        u.iter()
            .zip(&self.problem.parameters)
            .map(|(x, p)| p.lower + x.clamp(0.0, 1.0) * (p.upper - p.lower))
            .collect()
    }

    /// Fits the surrogates and samples the posterior on the evaluations so far. Stopped
    /// ([`Self::set_stop`]), it leaves the calibrator as it was before the call.
    pub fn update(&mut self) -> Result<&Posterior, BayesError> {
        let (round, hyperparameters) = (self.round, self.hyperparameters.clone());
        match self.update_round() {
            Ok(()) => Ok(self.posterior.as_ref().expect("just set")),
            Err(e) => {
                if e == BayesError::Stopped {
                    self.round = round;
                    self.hyperparameters = hyperparameters;
                }
                Err(e)
            }
        }
    }

    fn update_round(&mut self) -> Result<(), BayesError> {
        self.round += 1;
        let k = self.problem.targets.len();
        let d = self.problem.parameters.len();
        let mut surrogates = Vec::with_capacity(k);
        let mut feasibility = Vec::with_capacity(k);
        for t in 0..k {
            let mut x = Vec::new();
            let mut y = Vec::new();
            let mut outcomes = Vec::new();
            for e in &self.evaluations {
                let u = self.unit(&e.point);
                match e.responses.get(t).copied().flatten() {
                    Some(v) if v.is_finite() => {
                        x.push(u.clone());
                        y.push(v);
                        outcomes.push((u, true));
                    }
                    _ => outcomes.push((u, false)),
                }
            }
            if x.len() < 3 {
                return Err(BayesError::TooFewResponses {
                    target: self.problem.targets[t].name.clone(),
                    responses: x.len(),
                });
            }
            let gp = GaussianProcess::fit_until(&x, &y, self.hyperparameters[t].as_ref(), &|| {
                self.stopped()
            })?;
            self.hyperparameters[t] = Some(gp.hyperparameters());
            surrogates.push(gp);
            feasibility.push(Feasibility::new(outcomes));
        }
        let targets = &self.problem.targets;
        let loglik = |u: &[f64]| -> f64 {
            let mut l = 0.0;
            for ((gp, t), f) in surrogates.iter().zip(targets).zip(&feasibility) {
                let (mu, v) = gp.predict(u);
                l += t.log_likelihood(mu, v);
                if f.failures() > 0 {
                    l += f.probability(u).max(1e-300).ln();
                }
            }
            l
        };
        let mut rng = self.rng(self.round + 1000);
        let stop = || self.stopped();
        let unit_samples =
            posterior::sample_until(&loglik, d, self.settings.particles, &mut rng, &stop)
                .ok_or(BayesError::Stopped)?;
        let ranges: Vec<(f64, f64)> = self
            .problem
            .parameters
            .iter()
            .map(|p| (p.lower, p.upper))
            .collect();
        let summary = posterior::summarise(&unit_samples, &ranges);
        let predictions = (0..k)
            .map(|t| {
                let gp = &surrogates[t];
                let mut draws: Vec<f64> = unit_samples
                    .iter()
                    .map(|u| {
                        let (m, v) = gp.predict(u);
                        m + v.sqrt() * standard_normal(&mut rng)
                    })
                    .collect();
                let mean = draws.iter().sum::<f64>() / draws.len() as f64;
                draws.sort_by(f64::total_cmp);
                let responses = self
                    .evaluations
                    .iter()
                    .filter(|e| e.responses.get(t).copied().flatten().is_some())
                    .count();
                Prediction {
                    mean,
                    band_95: (
                        posterior::quantile(&draws, 0.025),
                        posterior::quantile(&draws, 0.975),
                    ),
                    scatter_sd: gp.scatter_sd(),
                    responses,
                    failures: self.evaluations.len() - responses,
                }
            })
            .collect();
        let samples = unit_samples.iter().map(|u| self.from_unit(u)).collect();
        self.previous = self.posterior.take().map(|p| p.summary);
        self.rounds.push(RoundRecord {
            points: self.evaluations.len(),
            simulations: self.simulations(),
            means: summary.marginals.iter().map(|m| m.mean).collect(),
            intervals: summary.marginals.iter().map(|m| m.interval_95).collect(),
        });
        self.posterior = Some(Posterior {
            samples,
            summary,
            predictions,
            surrogates,
            feasibility,
        });
        Ok(())
    }

    /// Whether the posterior moved less than [`Settings::change`] since the previous update.
    pub fn converged(&self) -> bool {
        let (Some(now), Some(before)) = (&self.posterior, &self.previous) else {
            return false;
        };
        let c = self.settings.change;
        now.summary
            .marginals
            .iter()
            .zip(&before.marginals)
            .all(|(a, b)| {
                let wa = a.interval_95.1 - a.interval_95.0;
                let wb = b.interval_95.1 - b.interval_95.0;
                (a.mean - b.mean).abs() <= c * a.sd.max(b.sd) && (wa - wb).abs() <= c * wa.max(wb)
            })
    }

    /// Updates the posterior with the evaluations told so far and decides: more points, or stop.
    ///
    /// When failed runs left a target with too few responses for its surrogate (fewer than 3),
    /// the design is extended by a batch of space-filling points away from every run so far
    /// ([`design::augment`]), as long as the budget pays for them; past that the error says so.
    pub fn decide(&mut self) -> Result<Decision, BayesError> {
        let k = self.problem.targets.len();
        let spent = self.simulations() + self.confirmation_simulations();
        let left = self.settings.budget.saturating_sub(spent) / k;
        match self.update() {
            Ok(_) => {}
            Err(BayesError::TooFewResponses { .. }) if left > 0 => {
                let existing: Vec<Vec<f64>> = self
                    .evaluations
                    .iter()
                    .map(|e| self.unit(&e.point))
                    .collect();
                // Per target, the chance that a run gives a response (feasibility.rs); a point
                // must give every target's.
                let feasibility: Vec<Feasibility> = (0..k)
                    .map(|t| {
                        Feasibility::new(self.evaluations.iter().zip(&existing).map(|(e, u)| {
                            let ok = e
                                .responses
                                .get(t)
                                .copied()
                                .flatten()
                                .is_some_and(f64::is_finite);
                            (u.clone(), ok)
                        }))
                    })
                    .collect();
                let weight = |u: &[f64]| feasibility.iter().map(|f| f.probability(u)).product();
                let mut rng = self.rng(self.round);
                let d = self.problem.parameters.len();
                let n = self.settings.batch.min(left);
                let more = design::augment(&existing, n, d, &mut rng, weight);
                return Ok(Decision::Run(
                    more.iter().map(|u| self.from_unit(u)).collect(),
                ));
            }
            Err(e) => return Err(e),
        }
        if left == 0 {
            return Ok(Decision::Stop(StopReason::Budget));
        }
        if self.converged() {
            return Ok(Decision::Stop(StopReason::Converged));
        }
        let batch = self.settings.batch.min(left);
        let post = self.posterior.as_ref().expect("updated");
        let d = self.problem.parameters.len();
        let unit_samples: Vec<Vec<f64>> = post.samples.iter().map(|p| self.unit(p)).collect();
        let models: Vec<acquisition::Model<'_>> = post
            .surrogates
            .iter()
            .zip(&self.problem.targets)
            .zip(&post.feasibility)
            .map(|((s, t), f)| acquisition::Model {
                surrogate: s,
                target_variance: t.uncertainty.variance(),
                feasibility: f,
            })
            .collect();
        let mut rng = self.rng(self.round);
        let chosen = acquisition::choose(&models, &unit_samples, d, batch, &mut rng);
        Ok(Decision::Run(
            chosen.iter().map(|u| self.from_unit(u)).collect(),
        ))
    }

    /// The point the confirmation runs at: the posterior mean [unit of each parameter].
    pub fn posterior_mean(&self) -> Option<Vec<f64>> {
        self.posterior
            .as_ref()
            .map(|p| p.summary.marginals.iter().map(|m| m.mean).collect())
    }
}

fn latin_points(c: &Calibrator, rng: &mut Pcg64, n: usize) -> Vec<Vec<f64>> {
    design::latin_hypercube(n, c.problem.parameters.len(), rng)
        .iter()
        .map(|u| c.from_unit(u))
        .collect()
}
