//! The whole pipeline, in the paper's order:
//! modes → minimum-time trajectory (Eq. 2, 3) → testbed strategies A and B → identify the
//! hub operator on B's log (Eq. 7, 8; samples where the hub amplifier saturated left out)
//! → precompensate the hub (inverse of Eq. 7, only if the fit's status is ok; otherwise the
//! hub keeps q_1* and the summary says why) and re-run
//! → fit the elbow on data with the hub already precompensated (Eq. 9 by a bounded search,
//! and the windowed inverse of an Eq. 7 operator identified on the elbow; the better is
//! kept) → strategy C with the identified operators (the better of that single inverse and
//! the learning iteration from B, [`crate::precompensate::learn`], which applies the
//! inverse of the operators identified on B to each run's measured error); then strategy C
//! with the inverse of
//! the known servo loops carrying the optimal torques ([`crate::precompensate::servo_model`]);
//! the better of the two C runs (smaller maximum tip deviation) is reported as C, both are
//! kept → files, summary and report.
//!
//! [`run_pipeline`] writes every file of the output folder (see `write_outputs`) into a
//! staging folder beside it and renames that into place when all are written: a run that
//! fails or is stopped leaves an existing output folder as it was, a run that succeeds
//! replaces it as a whole. The CLI's `flexslew run` is a thin wrapper around it.

mod folder;
mod outputs;

pub use outputs::summary_json;

use crate::commands::JointCommands;
use crate::dynamics::{modes, ElbowJoint, HubBoundary, Modes};
use crate::fem::{inverse_kinematics, FeModel};
use crate::identify::{self, Fit, IdentifySettings, TransferFunction};
use crate::plan::{optimize, OptimizeResult, OptimizeSettings};
use crate::precompensate::{
    learn, operator_smoothing_s, precompensate, search_versine, ElbowMethod, HubMethod,
    LearnSettings, Learner, PrecompSettings, SearchResult, ServoModel, Versine, VersineSearch,
    OPERATOR_GAIN_LIMIT,
};
use crate::testbed::{run_testbed, Strategy, TestbedRun, TestbedSettings};
use crate::trajectory::Trajectory;
use crate::Robot;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Settings of [`run_pipeline`]: the settings of each stage, with their own defaults.
#[derive(Debug, Clone)]
pub struct PipelineSettings {
    /// The minimum-time problem. Default [`OptimizeSettings::default`].
    pub optimize: OptimizeSettings,
    /// The testbed runs. Default [`TestbedSettings::default`].
    pub testbed: TestbedSettings,
    /// Identification of the hub and elbow operators. Default: no window, i.e. the whole
    /// log for the hub (maneuver and settling; a window given here is used instead), the
    /// elbow's active window for the elbow; saturated samples left out of both
    /// (`exclude_saturated`).
    pub identify: IdentifySettings,
    /// Precompensation with the identified operators. Default (`None`):
    /// [`PrecompSettings::for_robot`] with `smoothing_s` =
    /// [`identified_smoothing_s`](Self::identified_smoothing_s); `Some` is used as given.
    pub precompensate: Option<PrecompSettings>,
    /// Standard deviation of the Gaussian low-pass of the desired histories before the
    /// identified operators are inverted, s (when `precompensate` is `None`; 0: none).
    /// Default `None`: the operator rule, [`operator_smoothing_s`] of the hub operator
    /// identified on B with [`OPERATOR_GAIN_LIMIT`] (the narrowest low-pass after which its
    /// inverse amplifies no frequency more than twice its static gain; 27.1 ms on the
    /// default line), or the band rule when the hub operator is not inverted
    /// (`docs/identification.md`, "The band of the desired histories").
    pub identified_smoothing_s: Option<f64>,
    /// The same, before the servo-model inverse, s. Default `None`: the band rule (the
    /// low-pass whose gain at the optimum's rest cutoff is 1 %).
    pub servo_model_smoothing_s: Option<f64>,
    /// Which precompensation strategy C reports. Default [`CChoice::Best`].
    pub strategy_c: CChoice,
    /// The bounded search for Eq. (9)'s K_2, Ω, t_0. Default [`VersineSearch::default`]
    /// (started from the paper's Table 3).
    pub versine_search: VersineSearch,
    /// Interval of the node-position frames written for the animations, s (0.001 to 1).
    /// Default 0.01.
    pub frame_interval: f64,
    /// Write the HTML report and figures. Default true with the `plot` feature (which the
    /// report needs), false without.
    pub report: bool,
    /// Leave out of each fit the samples where that joint's amplifier was saturated
    /// (|τ| ≥ τ_max), and `saturation_recovery_s` after each episode: Eq. (7) is a linear
    /// operator and does not describe a clipped servo. Default true.
    pub exclude_saturated: bool,
    /// See `exclude_saturated`, s (0 to 1). Default 0.05.
    pub saturation_recovery_s: f64,
    /// Iterations of the paper's hub step after the first (0 to 20): identify the hub on the
    /// hub-precompensated run and invert again. They stop when the coefficients change by
    /// less than `hub_iteration_tolerance` or a fit is not ok (the last ok operator is
    /// kept). Default 4 (measured on the default line: C by the identified operators
    /// 8.4 cm with none, 6.5 cm with them; `docs/identification.md`).
    pub hub_iterations: usize,
    /// See `hub_iterations`: relative change of the coefficients. Default 0.01.
    pub hub_iteration_tolerance: f64,
    /// The learning route to C by the identified operators ([`crate::precompensate::learn`]):
    /// from B's run, each run's low-passed encoder error is corrected by the inverse of the
    /// operators identified on B (hub on its whole log, elbow in its active window; an
    /// elbow operator that is not ok is replaced by the unit operator); the run with the
    /// smallest maximum tip deviation on [0, t_f] is kept, and C by the identified operators
    /// is the better of it and the single inverse (the paper's step). Default
    /// [`LearnSettings::default`] (10 runs); `iterations` 0 switches it off.
    pub learning: LearnSettings,
    /// Run the later stages on the optimizer's best point when it violates a constraint
    /// (the summary says so). Default false: stop with the optimizer's report. A feasible
    /// point that did not pass the optimality test always goes on (`optimize.converged` is
    /// false in the summary).
    pub continue_infeasible: bool,
    /// The command line recorded in the report's provenance. Default `None` ("not recorded").
    pub command_line: Option<String>,
    /// An optimum to reuse instead of solving the minimum-time problem: the result of
    /// [`optimize`] on the same robot and `optimize` settings (the optimizer's design model
    /// does not see the testbed's servos, sensors or truth model, so one optimum serves a
    /// study of those). Default `None`: solve it.
    pub optimum: Option<OptimizeResult>,
}

impl Default for PipelineSettings {
    fn default() -> Self {
        PipelineSettings {
            optimize: OptimizeSettings::default(),
            testbed: TestbedSettings::default(),
            identify: IdentifySettings::default(),
            precompensate: None,
            identified_smoothing_s: None,
            servo_model_smoothing_s: None,
            strategy_c: CChoice::Best,
            versine_search: VersineSearch::default(),
            frame_interval: 0.01,
            report: cfg!(feature = "plot"),
            exclude_saturated: true,
            saturation_recovery_s: 0.05,
            hub_iterations: 4,
            hub_iteration_tolerance: 0.01,
            learning: LearnSettings::default(),
            continue_infeasible: false,
            command_line: None,
            optimum: None,
        }
    }
}

impl PipelineSettings {
    /// Check the settings before any work: each stage's (`validate` of the optimizer's,
    /// testbed's, identification's, precompensation's and versine search's settings) and
    /// the pipeline's own; the first bad field is named in the error.
    pub fn validate(&self) -> Result<(), PipelineError> {
        self.optimize.validate()?;
        let bad = |field: &'static str, value: f64, expected: &'static str| {
            Err(PipelineError::Setting {
                field,
                value: value.to_string(),
                expected,
            })
        };
        let smoothing = "a standard deviation from 0 to 0.5 s";
        for (field, v) in [
            ("identified_smoothing_s", self.identified_smoothing_s),
            ("servo_model_smoothing_s", self.servo_model_smoothing_s),
        ] {
            if let Some(v) = v.filter(|v| !(0.0..=0.5).contains(v)) {
                return bad(field, v, smoothing);
            }
        }
        if self.hub_iterations > 20 {
            return bad(
                "hub_iterations",
                self.hub_iterations as f64,
                "0 to 20 iterations",
            );
        }
        if !(1e-9..=1.0).contains(&self.hub_iteration_tolerance) {
            return bad(
                "hub_iteration_tolerance",
                self.hub_iteration_tolerance,
                "a relative change from 1e-9 to 1",
            );
        }
        if !(0.0..=1.0).contains(&self.saturation_recovery_s) {
            return bad(
                "saturation_recovery_s",
                self.saturation_recovery_s,
                "a time from 0 to 1 s",
            );
        }
        if !(1e-3..=1.0).contains(&self.frame_interval) {
            return bad(
                "frame_interval",
                self.frame_interval,
                "an interval from 0.001 to 1 s",
            );
        }
        self.testbed
            .validate()
            .map_err(|e| setting_of("testbed", e))?;
        self.identify
            .validate()
            .map_err(|e| setting_of("identify", e))?;
        if let Some(p) = &self.precompensate {
            p.validate().map_err(|e| setting_of("precompensate", e))?;
        }
        self.versine_search
            .validate()
            .map_err(|e| setting_of("versine_search", e))?;
        self.learning
            .validate()
            .map_err(|e| setting_of("learning", e))?;
        if self.report && !cfg!(feature = "plot") {
            return Err(PipelineError::Setting {
                field: "report",
                value: "true".into(),
                expected: "false: this build has no `plot` feature to draw the report",
            });
        }
        Ok(())
    }
}

/// The precompensation behind strategy C.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CChoice {
    /// The paper's: inverses of the operators identified on the testbed (Eq. 7–9).
    Identified,
    /// The inverse of the known servo loops with the optimal torques as their load.
    ServoModel,
    /// Whichever of the two gives the smaller maximum tip deviation.
    Best,
}

impl CChoice {
    /// The name used in files and summaries.
    pub fn name(&self) -> &'static str {
        match self {
            CChoice::Identified => "identified",
            CChoice::ServoModel => "servo_model",
            CChoice::Best => "best",
        }
    }
}

/// A stage of the pipeline, for progress reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    Modes,
    Optimize,
    TestbedA,
    TestbedB,
    IdentifyHub,
    TestbedHub,
    ElbowVersine,
    ElbowInverse,
    TestbedC,
    ServoModel,
    Report,
}

impl Stage {
    /// A short human-readable name.
    pub fn label(&self) -> &'static str {
        match self {
            Stage::Modes => "modes",
            Stage::Optimize => "minimum-time trajectory (Eq. 3)",
            Stage::TestbedA => "testbed, strategy A (open loop)",
            Stage::TestbedB => "testbed, strategy B (PD servos)",
            Stage::IdentifyHub => "identify the hub operator",
            Stage::TestbedHub => "testbed, hub precompensated",
            Stage::ElbowVersine => "elbow: search K2, Omega, t0 of Eq. (9)",
            Stage::ElbowInverse => "elbow: windowed inverse of Eq. (7)",
            Stage::TestbedC => "testbed, strategy C (identified operators)",
            Stage::ServoModel => "testbed, strategy C (servo-model inverse)",
            Stage::Report => "report",
        }
    }

    /// All stages in order.
    pub const ALL: [Stage; 11] = [
        Stage::Modes,
        Stage::Optimize,
        Stage::TestbedA,
        Stage::TestbedB,
        Stage::IdentifyHub,
        Stage::TestbedHub,
        Stage::ElbowVersine,
        Stage::ElbowInverse,
        Stage::TestbedC,
        Stage::ServoModel,
        Stage::Report,
    ];
}

/// What the progress callback is told.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    /// A stage begins.
    Started(Stage),
    /// Work inside a stage (e.g. a solver iteration or a search evaluation): a counter.
    Tick(Stage, usize),
    /// A stage ended after this many seconds.
    Finished(Stage, f64),
    /// An iteration of the optimizer or an evaluation of the elbow search, for a label.
    Step(Stage, Step),
}

/// What one iteration inside a stage reached.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Step {
    /// The optimizer: its phase, the iteration `k` of the phase's `limit`, t_f (s) and the
    /// constraint violation.
    Optimizer {
        phase: crate::plan::Phase,
        k: usize,
        limit: usize,
        t_f: f64,
        violation: f64,
    },
    /// The elbow search: evaluation `k` of `limit`, its objective (RMS plus maximum elbow
    /// error over [0, t_f]) and the smallest so far, degrees.
    ElbowSearch {
        k: usize,
        limit: usize,
        error_deg: f64,
        best_deg: f64,
    },
}

/// One iteration of the hub's identify–invert step (after the first, on B's log).
#[derive(Debug, Clone)]
pub struct HubIteration {
    /// 1, 2, …
    pub iteration: usize,
    /// The operator identified on the previous hub-precompensated run.
    pub fit: Fit,
    /// Largest relative change of its coefficients from the previous operator.
    pub change: f64,
    /// The metrics of the run it was identified on.
    pub prior_run: crate::testbed::TestbedMetrics,
}

/// One of the two elbow precompensations tried.
#[derive(Debug, Clone)]
pub struct ElbowCandidate {
    /// "versine" (Eq. 9) or "window_inverse".
    pub method: &'static str,
    pub elbow: ElbowMethod,
    /// Maximum elbow tracking error of the testbed run with it, degrees.
    pub elbow_error_deg: f64,
    /// RMS elbow tracking error on [0, t_f] of that run, degrees.
    pub elbow_rms_error_deg: f64,
    /// The objective the candidates are compared by: RMS plus maximum elbow error, degrees.
    pub objective: f64,
    /// Maximum tip deviation of that run, m.
    pub max_tip_deviation_m: f64,
}

/// Everything the pipeline computed.
#[derive(Debug, Clone)]
pub struct PipelineResult {
    pub robot: Robot,
    pub modes: Modes,
    /// Boundary conditions of `modes`.
    pub modes_condition: String,
    pub optimum: OptimizeResult,
    pub a: TestbedRun,
    pub b: TestbedRun,
    /// The run with only the hub precompensated.
    pub hub_only: TestbedRun,
    /// Which run is strategy C ([`PipelineResult::c`]): [`CChoice::Identified`] or
    /// [`CChoice::ServoModel`].
    pub c_method: CChoice,
    /// C with the identified operators (the paper's method).
    pub c_identified: TestbedRun,
    /// C with the servo-model inverse on both joints.
    pub c_servo_model: TestbedRun,
    pub hub_fit: Fit,
    /// The iterations of the hub's identify–invert step after the first
    /// ([`PipelineSettings::hub_iterations`]); `hub_fit` is the last ok one.
    pub hub_iterations: Vec<HubIteration>,
    /// Whether the hub command of C (identified) is the inverse of `hub_fit`; when the fit's
    /// status is not ok it is not inverted and the hub is commanded with q_1* (strategy B's
    /// command), as this says.
    pub hub_inverted: bool,
    /// The elbow operator identified on the hub-precompensated run (if the fit succeeded).
    pub elbow_fit: Option<Fit>,
    /// Which route gave [`PipelineResult::c_identified`]: "paper_step" (the identified
    /// operators inverted once, Eq. 7–9) or "learning" ([`PipelineSettings::learning`]).
    pub identified_route: &'static str,
    /// The paper's step's C run (the single inverse), whichever route is reported.
    pub c_paper_step: crate::testbed::TestbedMetrics,
    /// The learning route: the correction operator of each joint ("inverse", "unit" or
    /// "none") and the metrics of each run (run 0 is B), empty if switched off.
    pub learning_learners: [&'static str; 2],
    pub learning_runs: Vec<crate::testbed::TestbedMetrics>,
    /// Why strategy C is the run it is, in words.
    pub c_reason: String,
    /// Notes on fallbacks taken (a fit not inverted, a candidate dropped), in words.
    pub notes: Vec<String>,
    pub versine: SearchResult,
    /// The box of the search, lower and upper (K_2, Ω, t_0), t_0 within the maneuver.
    pub versine_bounds: ([f64; 3], [f64; 3]),
    pub elbow_candidates: Vec<ElbowCandidate>,
    /// Index in `elbow_candidates` of the one used for strategy C.
    pub elbow_choice: usize,
    /// The elbow's active window, s.
    pub elbow_window: Option<(f64, f64)>,
    /// The band of the desired histories ([`desired_band_hz`]), Hz, and the standard
    /// deviations of the low-pass applied to them before the identified operators' and
    /// the servo-model inverse, s.
    pub desired_band_hz: f64,
    pub smoothing_s: [f64; 2],
    /// Where each σ came from: `operator` (the operator rule), `band` (the band rule) or
    /// `given` (a setting).
    pub smoothing_rules: [&'static str; 2],
    /// The operator the operator rule was applied to (the hub's, identified on B).
    pub smoothing_operator: Option<TransferFunction>,
    /// The commands of the two C alternatives.
    pub commands_c_identified: JointCommands,
    pub commands_c_servo_model: JointCommands,
    /// Wall time of each stage, s.
    pub stage_seconds: Vec<(Stage, f64)>,
    pub total_seconds: f64,
    /// Files written.
    pub files: Vec<PathBuf>,
}

/// A stage that failed, with what was done before it.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    #[error("minimum-time trajectory: {0}")]
    Plan(crate::plan::PlanError),
    #[error("the minimum-time problem has no feasible point ({status}); best point t_f = {t_f:.4} s; violated: {violations}")]
    Infeasible {
        status: String,
        t_f: f64,
        violations: String,
    },
    #[error("testbed ({stage}): {error}")]
    Testbed {
        stage: &'static str,
        error: crate::testbed::TestbedError,
    },
    #[error("identification ({joint}): {error}")]
    Identify {
        joint: &'static str,
        error: crate::identify::IdentifyError,
    },
    #[error("servo log ({joint}): {error}")]
    Log {
        joint: &'static str,
        error: crate::identify::LogError,
    },
    #[error("precompensation: {0}")]
    Precompensate(crate::precompensate::PrecompError),
    #[error("modes: {0}")]
    Dynamics(crate::dynamics::DynamicsError),
    #[error("the maneuver's start point is outside the arm's workspace")]
    Unreachable,
    #[error("writing {path}: {error}")]
    Write { path: String, error: std::io::Error },
    #[error("report: {0}")]
    Report(String),
    #[error("setting `{field}` = {value}: expected {expected}")]
    Setting {
        field: &'static str,
        value: String,
        expected: &'static str,
    },
    /// A stage's setting out of its range.
    #[error("setting {0}")]
    Range(crate::io::OutOfRange),
    #[error("output folder {path}: {message}")]
    OutputFolder { path: String, message: String },
    #[error("stopped during {}; nothing was written", .stage.label())]
    Stopped { stage: Stage },
}

// Each inner error is part of the message (said once), not also a `source` that a chain
// printer would repeat.
impl From<crate::plan::PlanError> for PipelineError {
    fn from(e: crate::plan::PlanError) -> Self {
        PipelineError::Plan(e)
    }
}

impl From<crate::precompensate::PrecompError> for PipelineError {
    fn from(e: crate::precompensate::PrecompError) -> Self {
        PipelineError::Precompensate(e)
    }
}

impl From<crate::dynamics::DynamicsError> for PipelineError {
    fn from(e: crate::dynamics::DynamicsError) -> Self {
        PipelineError::Dynamics(e)
    }
}

impl From<crate::io::OutOfRange> for PipelineError {
    fn from(e: crate::io::OutOfRange) -> Self {
        PipelineError::Range(e)
    }
}

/// A stage's settings error, its field named from the pipeline's settings (`prefix.field`).
fn setting_of(prefix: &str, e: crate::io::OutOfRange) -> PipelineError {
    PipelineError::Range(crate::io::OutOfRange {
        field: format!("{prefix}.{}", e.field),
        ..e
    })
}

/// `progress`'s answer as a result: [`rqp::Action::Stop`] becomes [`PipelineError::Stopped`].
fn emit(progress: &mut dyn FnMut(Event) -> rqp::Action, e: Event) -> Result<(), PipelineError> {
    match progress(e) {
        rqp::Action::Continue => Ok(()),
        rqp::Action::Stop => Err(PipelineError::Stopped { stage: e.stage() }),
    }
}

impl Event {
    /// The stage the event is about.
    pub fn stage(&self) -> Stage {
        match *self {
            Event::Started(s) | Event::Tick(s, _) | Event::Finished(s, _) | Event::Step(s, _) => s,
        }
    }
}

/// The band of the desired joint histories that the optimum controls, Hz: the rest cutoff
/// of the transcription it reports (the last of its `levels`; the flexible modes below it
/// are brought to rest at t_f, those above are not), or `settings.cutoff_hz` when it
/// records no level.
pub fn desired_band_hz(optimum: &OptimizeResult, settings: &OptimizeSettings) -> f64 {
    optimum
        .levels
        .last()
        .map_or(settings.cutoff_hz, |l| l.cutoff_hz)
}

/// Run the whole pipeline on `robot` and write the output folder `out`.
///
/// `out` is checked before any work (it must be absent, or a folder holding only files
/// flexslew writes) and written as a whole at the end (see the module documentation);
/// `settings` are checked first ([`PipelineSettings::validate`]).
/// `progress` is told of every stage and of the work inside it; returning
/// [`rqp::Action::Stop`] ends the run with [`PipelineError::Stopped`] at the next event
/// (the optimizer stops at its next progress report), writing nothing.
pub fn run_pipeline(
    robot: &Robot,
    settings: &PipelineSettings,
    out: &Path,
    progress: &mut dyn FnMut(Event) -> rqp::Action,
) -> Result<PipelineResult, PipelineError> {
    let start = Instant::now();
    settings.validate()?;
    let mut staging = folder::Staging::new(out)?;
    let mut stage_seconds = Vec::new();
    let mut timed = |stage: Stage,
                     progress: &mut dyn FnMut(Event) -> rqp::Action,
                     t0: Instant|
     -> Result<(), PipelineError> {
        let s = t0.elapsed().as_secs_f64();
        stage_seconds.push((stage, s));
        emit(progress, Event::Finished(stage, s))
    };

    // Modes about the start configuration, hub clamped, elbow free (the servo-held hub).
    emit(progress, Event::Started(Stage::Modes))?;
    let t0 = Instant::now();
    let q_a = inverse_kinematics(robot, robot.maneuver.start, robot.maneuver.elbow)
        .ok_or(PipelineError::Unreachable)?;
    let model = FeModel::new(robot);
    let md = modes(&model, q_a[1], HubBoundary::Clamped, ElbowJoint::Free)?;
    let modes_condition = format!(
        "hub clamped, elbow free, elbow angle {:.1}°",
        q_a[1].to_degrees()
    );
    timed(Stage::Modes, progress, t0)?;

    emit(progress, Event::Started(Stage::Optimize))?;
    let t0 = Instant::now();
    let (mut solves, mut stopped) = (0, false);
    let os = &settings.optimize;
    let optimum = match &settings.optimum {
        Some(given) => Ok(given.clone()),
        None => optimize(robot, os, &mut |p| {
            let (k, limit) = match p.phase {
                crate::plan::Phase::Search => {
                    solves += 1;
                    (solves, os.search.max_solves)
                }
                crate::plan::Phase::Newton => {
                    (p.info.map_or(0, |i| i.iteration), os.sqp.max_iterations)
                }
                crate::plan::Phase::Bfgs => (p.info.map_or(0, |i| i.iteration), os.rqp_iterations),
            };
            let step = Step::Optimizer {
                phase: p.phase,
                k,
                limit,
                t_f: p.t_f,
                violation: p.violation,
            };
            let action = progress(Event::Step(Stage::Optimize, step));
            stopped |= action == rqp::Action::Stop;
            action
        }),
    };
    if stopped {
        return Err(PipelineError::Stopped {
            stage: Stage::Optimize,
        });
    }
    let optimum = optimum?;
    if !optimum.status.feasible() && !settings.continue_infeasible {
        return Err(PipelineError::Infeasible {
            status: optimum.status.to_string(),
            t_f: optimum.t_f,
            violations: optimum.violations.join("; "),
        });
    }
    timed(Stage::Optimize, progress, t0)?;
    let tr = &optimum.trajectory;

    let testbed = |stage: &'static str, strategy: Strategy, s: &TestbedSettings| {
        run_testbed(robot, tr, strategy, s).map_err(|error| PipelineError::Testbed { stage, error })
    };
    emit(progress, Event::Started(Stage::TestbedA))?;
    let t0 = Instant::now();
    let a = testbed("A", Strategy::A, &settings.testbed)?;
    timed(Stage::TestbedA, progress, t0)?;
    emit(progress, Event::Started(Stage::TestbedB))?;
    let t0 = Instant::now();
    let b = testbed("B", Strategy::B, &settings.testbed)?;
    timed(Stage::TestbedB, progress, t0)?;

    // Hub: identify on B's encoder log, invert, re-run; then iterate the step.
    emit(progress, Event::Started(Stage::IdentifyHub))?;
    let t0 = Instant::now();
    let t_f = optimum.t_f;
    // The hub fit's window: the whole log unless one is given (the inverse's commands run
    // on through the tail and the settling, where the hub servo is still active).
    let hub_settings = settings.identify;
    let mut notes = Vec::new();
    let hub_fit =
        identify::identify(&fit_log(robot, settings, &b, 1)?, &hub_settings).map_err(|error| {
            PipelineError::Identify {
                joint: "hub",
                error,
            }
        })?;
    let hub_inverted = hub_fit.fit_status.is_ok();
    let first_hub_fit = hub_fit.clone();
    let hub = if hub_inverted {
        HubMethod::Inverse(hub_fit.tf)
    } else {
        notes.push(format!(
            "hub operator not inverted ({}); the hub is commanded with q1* instead",
            hub_fit.fit_status
        ));
        HubMethod::Optimal
    };
    // The band rule (docs/identification.md, "The band of the desired histories").
    let band_hz = desired_band_hz(&optimum, &settings.optimize);
    let band_sigma = crate::precompensate::band_smoothing_s(band_hz)?;
    // The operator rule on the hub operator identified on B, when it is inverted; else
    // (no operator to derive it from) the band rule.
    let smoothing_operator = match &hub {
        HubMethod::Inverse(tf) => Some(*tf),
        _ => None,
    };
    let (rule, rule_sigma) = match &smoothing_operator {
        Some(tf) => ("operator", operator_smoothing_s(tf, OPERATOR_GAIN_LIMIT)),
        None => ("band", band_sigma),
    };
    let given = |s: Option<f64>, rule| if s.is_some() { "given" } else { rule };
    let smoothing_rules = [
        match settings.precompensate {
            Some(_) => "given",
            None => given(settings.identified_smoothing_s, rule),
        },
        given(settings.servo_model_smoothing_s, "band"),
    ];
    let precomp = settings.precompensate.unwrap_or(PrecompSettings {
        smoothing_s: settings.identified_smoothing_s.unwrap_or(rule_sigma),
        ..PrecompSettings::for_robot(robot)
    });
    let hub_cmd = precompensate(tr, &hub, &ElbowMethod::Optimal, &precomp)?;
    timed(Stage::IdentifyHub, progress, t0)?;
    emit(progress, Event::Started(Stage::TestbedHub))?;
    let t0 = Instant::now();
    let mut hub_only = testbed(
        "hub precompensated",
        Strategy::C(hub_cmd.commands.clone()),
        &settings.testbed,
    )?;
    // The paper's step iterated: identify on the hub-precompensated run, invert again, until
    // the operator stops changing or a fit is not ok (the last ok operator is kept).
    let (mut hub_fit, mut hub, mut hub_history) = (hub_fit, hub, Vec::new());
    for it in 1..=if hub_inverted {
        settings.hub_iterations
    } else {
        0
    } {
        let next = match identify::identify(&fit_log(robot, settings, &hub_only, 1)?, &hub_settings)
        {
            Ok(f) => f,
            Err(e) => {
                notes.push(format!(
                    "hub iteration {it}: identification failed ({e}); the previous operator is kept"
                ));
                break;
            }
        };
        let change = relative_change(&hub_fit.tf, &next.tf);
        let ok = next.fit_status.is_ok();
        hub_history.push(HubIteration {
            iteration: it,
            fit: next.clone(),
            change,
            prior_run: hub_only.metrics,
        });
        if !ok {
            notes.push(format!(
                "hub iteration {it}: fit not ok ({}); the operator of iteration {} is kept",
                next.fit_status,
                it - 1
            ));
            break;
        }
        hub_fit = next;
        hub = HubMethod::Inverse(hub_fit.tf);
        let cmd = precompensate(tr, &hub, &ElbowMethod::Optimal, &precomp)?;
        hub_only = testbed(
            "hub precompensated",
            Strategy::C(cmd.commands),
            &settings.testbed,
        )?;
        emit(progress, Event::Tick(Stage::TestbedHub, it))?;
        if change < settings.hub_iteration_tolerance {
            break;
        }
    }
    timed(Stage::TestbedHub, progress, t0)?;

    // Elbow, on data with the hub precompensated: Eq. (9) by a bounded search over short
    // testbed runs (tracking only matters on [0, t_f]), and the windowed Eq. (7) inverse.
    let window = precompensate(
        tr,
        &hub,
        &ElbowMethod::Versine(crate::precompensate::PAPER_VERSINE),
        &precomp,
    )?
    .elbow_window;
    let short = TestbedSettings {
        settle_time: 0.0,
        ..settings.testbed.clone()
    };
    emit(progress, Event::Started(Stage::ElbowVersine))?;
    let t0 = Instant::now();
    let (mut evals, mut best_deg) = (0, f64::INFINITY);
    let versine_settings = settings.versine_search.within_maneuver(t_f);
    let limit = versine_settings.max_evaluations;
    let versine = search_versine(
        |k2, omega, t0| -> Result<f64, PipelineError> {
            evals += 1;
            emit(progress, Event::Tick(Stage::ElbowVersine, evals))?;
            let cmd = precompensate(
                tr,
                &hub,
                &ElbowMethod::Versine(Versine { k2, omega, t0 }),
                &precomp,
            )?;
            let run = testbed("elbow search", Strategy::C(cmd.commands), &short)?;
            let objective_deg = elbow_objective(&run, tr);
            best_deg = best_deg.min(objective_deg);
            let step = Step::ElbowSearch {
                k: evals,
                limit,
                error_deg: objective_deg,
                best_deg,
            };
            emit(progress, Event::Step(Stage::ElbowVersine, step))?;
            Ok(objective_deg)
        },
        &versine_settings,
    )?;
    timed(Stage::ElbowVersine, progress, t0)?;

    emit(progress, Event::Started(Stage::ElbowInverse))?;
    let t0 = Instant::now();
    let mut candidates = vec![];
    let versine_elbow = ElbowMethod::Versine(versine.best);
    candidates.push(evaluate_elbow(
        robot,
        tr,
        &hub,
        "versine",
        versine_elbow,
        &precomp,
        &short,
    )?);
    let mut elbow_fit = None;
    if let Some(w) = window {
        let mut es = settings.identify;
        es.window = Some(w);
        // The elbow fit may fail where the elbow barely moves: then only Eq. (9) is offered.
        match identify::identify(&fit_log(robot, settings, &hub_only, 2)?, &es) {
            Ok(fit) if fit.fit_status.is_ok() => {
                match evaluate_elbow(
                    robot,
                    tr,
                    &hub,
                    "window_inverse",
                    ElbowMethod::WindowInverse(fit.tf),
                    &precomp,
                    &short,
                ) {
                    Ok(c) => candidates.push(c),
                    Err(e) => notes.push(format!("elbow windowed inverse not run: {e}")),
                }
                elbow_fit = Some(fit);
            }
            Ok(fit) => {
                notes.push(format!(
                    "elbow operator not inverted ({}); only Eq. (9) is offered",
                    fit.fit_status
                ));
                elbow_fit = Some(fit);
            }
            Err(e) => notes.push(format!(
                "elbow operator not identified ({e}); only Eq. (9) is offered"
            )),
        }
    } else {
        notes.push("no elbow active window: the elbow is commanded with q2*".into());
    }
    let elbow_choice = (0..candidates.len())
        .min_by(|&i, &j| candidates[i].objective.total_cmp(&candidates[j].objective))
        .unwrap_or(0);
    timed(Stage::ElbowInverse, progress, t0)?;

    emit(progress, Event::Started(Stage::TestbedC))?;
    let t0 = Instant::now();
    let c_cmd = precompensate(tr, &hub, &candidates[elbow_choice].elbow, &precomp)?;
    let paper_c = testbed("C", Strategy::C(c_cmd.commands.clone()), &settings.testbed)?;
    let c_paper_step = paper_c.metrics;
    let (mut c_identified, mut commands_c_identified) = (paper_c, c_cmd.commands);
    let mut identified_route = "paper_step";
    // The learning route from B, with the operators identified on B.
    let ls = settings.learning;
    let elbow_on_b = match window {
        Some(w) if ls.iterations > 0 => {
            let mut es = settings.identify;
            es.window = Some(w);
            identify::identify(&fit_log(robot, settings, &b, 2)?, &es).ok()
        }
        _ => None,
    };
    let learners = [
        if first_hub_fit.fit_status.is_ok() {
            Learner::Inverse(first_hub_fit.tf)
        } else {
            Learner::None
        },
        match &elbow_on_b {
            Some(f) if f.fit_status.is_ok() => Learner::Inverse(f.tf),
            _ => Learner::Unit,
        },
    ];
    let learner_name = |l: &Learner| match l {
        Learner::Inverse(_) => "inverse",
        Learner::Unit => "unit",
        Learner::None => "none",
    };
    let learning_learners = [learner_name(&learners[0]), learner_name(&learners[1])];
    let mut learning_runs = Vec::new();
    if ls.iterations > 0 {
        if learners[1] == Learner::Unit {
            notes.push(format!(
                "learning: the elbow operator identified on B is not ok ({}); the elbow's correction uses the unit operator",
                elbow_on_b
                    .as_ref()
                    .map_or("not identified".to_string(), |f| f.fit_status.to_string())
            ));
        }
        let learn_ts = TestbedSettings {
            settle_time: ls.extend_s,
            ..settings.testbed.clone()
        };
        let mut cmd = learn::extend(
            &crate::commands::JointCommands::from_trajectory(tr),
            ls.extend_s,
        );
        let mut run = b.clone();
        let mut best: Option<(f64, crate::commands::JointCommands)> = None;
        learning_runs.push(run.metrics);
        for it in 1..=ls.iterations {
            let error = learning_error(&run, tr, &cmd)?;
            learn::learning_step(&mut cmd, [&error[0], &error[1]], learners, window, &ls)?;
            run = testbed("C, learning", Strategy::C(cmd.clone()), &learn_ts)?;
            emit(progress, Event::Tick(Stage::TestbedC, it))?;
            learning_runs.push(run.metrics);
            let d = run.metrics.max_tip_deviation_m;
            if best.as_ref().is_none_or(|(bd, _)| d < *bd) {
                best = Some((d, cmd.clone()));
            }
        }
        if let Some((d, cmd)) = best {
            if d < c_identified.metrics.max_tip_deviation_m {
                c_identified = testbed("C", Strategy::C(cmd.clone()), &settings.testbed)?;
                commands_c_identified = cmd;
                identified_route = "learning";
            }
        }
    }
    timed(Stage::TestbedC, progress, t0)?;

    emit(progress, Event::Started(Stage::ServoModel))?;
    let t0 = Instant::now();
    let servo_sigma = settings.servo_model_smoothing_s.unwrap_or(band_sigma);
    let servo_cmd = precompensate(
        tr,
        &HubMethod::ServoModel(ServoModel::of(robot, 0)),
        &ElbowMethod::ServoModel(ServoModel::of(robot, 1)),
        &PrecompSettings {
            smoothing_s: servo_sigma,
            ..precomp
        },
    )?;
    let c_servo_model = testbed(
        "C, servo model",
        Strategy::C(servo_cmd.commands.clone()),
        &settings.testbed,
    )?;
    timed(Stage::ServoModel, progress, t0)?;
    let (di, ds) = (
        c_identified.metrics.max_tip_deviation_m,
        c_servo_model.metrics.max_tip_deviation_m,
    );
    let (c_method, c_reason) = match settings.strategy_c {
        CChoice::Best if ds < di => (
            CChoice::ServoModel,
            format!(
                "best of the two: the servo-model inverse's maximum tip deviation on [0, t_f] ({:.2} cm) is below the identified operators' ({:.2} cm)",
                100.0 * ds,
                100.0 * di
            ),
        ),
        CChoice::Best => (
            CChoice::Identified,
            format!(
                "best of the two: the identified operators' maximum tip deviation on [0, t_f] ({:.2} cm) is at most the servo-model inverse's ({:.2} cm)",
                100.0 * di,
                100.0 * ds
            ),
        ),
        other => (other, format!("chosen by the setting strategy_c = {}", other.name())),
    };

    let mut result = PipelineResult {
        robot: robot.clone(),
        modes: md,
        modes_condition,
        optimum,
        a,
        b,
        hub_only,
        c_method,
        c_identified,
        c_servo_model,
        hub_fit,
        hub_iterations: hub_history,
        hub_inverted,
        elbow_fit,
        identified_route,
        c_paper_step,
        learning_learners,
        learning_runs,
        c_reason,
        notes,
        versine,
        versine_bounds: (versine_settings.lower, versine_settings.upper),
        elbow_candidates: candidates,
        elbow_choice,
        elbow_window: window,
        desired_band_hz: band_hz,
        smoothing_s: [precomp.smoothing_s, servo_sigma],
        smoothing_rules,
        smoothing_operator,
        commands_c_identified,
        commands_c_servo_model: servo_cmd.commands,
        stage_seconds: Vec::new(),
        total_seconds: 0.0,
        files: Vec::new(),
    };
    let dir = staging.path().to_path_buf();
    result.files = outputs::write_outputs(&result, settings, &dir)?;
    #[cfg(feature = "plot")]
    if settings.report {
        emit(progress, Event::Started(Stage::Report))?;
        let t0 = Instant::now();
        let rs = crate::report::ReportSettings {
            robot: Some(robot.clone()),
            command_line: settings.command_line.clone(),
            ..Default::default()
        };
        let outcome = crate::report::write_report(&dir, &rs)
            .map_err(|e| PipelineError::Report(e.to_string()))?;
        result.files.push(outcome.html);
        timed(Stage::Report, progress, t0)?;
    }
    result.stage_seconds = stage_seconds;
    result.total_seconds = start.elapsed().as_secs_f64();
    // The summary again, now with the stage times.
    outputs::write_summary(&result, &dir)?;
    staging.commit()?;
    let out = staging.out();
    for f in &mut result.files {
        if let Ok(rel) = f.strip_prefix(&dir) {
            *f = out.join(rel);
        }
    }
    Ok(result)
}

impl PipelineResult {
    /// Strategy C: the run of [`PipelineResult::c_method`].
    pub fn c(&self) -> &TestbedRun {
        match self.c_method {
            CChoice::ServoModel => &self.c_servo_model,
            _ => &self.c_identified,
        }
    }

    /// Strategy C's commands.
    pub fn commands_c(&self) -> &JointCommands {
        match self.c_method {
            CChoice::ServoModel => &self.commands_c_servo_model,
            _ => &self.commands_c_identified,
        }
    }
}

/// θ_d − θ_m of both joints at each sample of `cmd` from `run`'s encoder log (q* held after
/// t_f); the log must cover the commands on the same time grid.
fn learning_error(
    run: &TestbedRun,
    tr: &Trajectory,
    cmd: &crate::commands::JointCommands,
) -> Result<[Vec<f64>; 2], PipelineError> {
    let rows = &run.log.rows;
    let n = cmd.samples.len();
    let last = tr.samples[tr.samples.len() - 1];
    let h = if n > 1 {
        cmd.samples[1].t - cmd.samples[0].t
    } else {
        1.0
    };
    if rows.len() < n || (0..n).any(|i| (rows[i].t - cmd.samples[i].t).abs() > 1e-6 * h) {
        return Err(PipelineError::Setting {
            field: "learning.extend_s",
            value: format!("{} log rows for {n} command samples", rows.len()),
            expected: "a testbed log on the commands' time grid covering them",
        });
    }
    let mut e = [Vec::with_capacity(n), Vec::with_capacity(n)];
    for (i, r) in rows.iter().take(n).enumerate() {
        let s = tr.samples.get(i).unwrap_or(&last);
        e[0].push(s.q1 - r.q1_enc);
        e[1].push(s.q2 - r.q2_enc);
    }
    Ok(e)
}

/// Largest relative change of the four coefficients from `a` to `b`.
fn relative_change(a: &identify::TransferFunction, b: &identify::TransferFunction) -> f64 {
    [(a.k, b.k), (a.n0, b.n0), (a.d1, b.d1), (a.d0, b.d0)]
        .iter()
        .map(|(x, y)| (x - y).abs() / y.abs())
        .fold(0.0, f64::max)
}

/// Joint `j`'s log for a fit: [`joint_log`] with the samples where its amplifier was
/// saturated left out (if `exclude_saturated`).
fn fit_log(
    robot: &Robot,
    settings: &PipelineSettings,
    run: &TestbedRun,
    j: u8,
) -> Result<identify::ServoLog, PipelineError> {
    let mut log = joint_log(run, j)?;
    if settings.exclude_saturated {
        let tau: Vec<f64> = run
            .log
            .rows
            .iter()
            .map(|r| if j == 1 { r.tau1 } else { r.tau2 })
            .collect();
        let tau_max = robot.motors[usize::from(j - 1)].torque_max;
        log.exclude_saturated(&tau, tau_max * (1.0 - 1e-9), settings.saturation_recovery_s);
    }
    Ok(log)
}

/// (maximum, RMS) of the elbow's encoder tracking error |q_2 − q_2*| on [0, t_f], degrees.
pub fn elbow_error_deg(run: &TestbedRun, tr: &Trajectory) -> (f64, f64) {
    let s = &tr.samples;
    let h = if s.len() > 1 { s[1].t - s[0].t } else { 1.0 };
    let t_f = s.last().map_or(0.0, |x| x.t);
    let (mut max, mut sum, mut n) = (0.0f64, 0.0, 0usize);
    for r in run.log.rows.iter().take_while(|r| r.t <= t_f + 1e-9 * h) {
        let i = ((r.t - s[0].t) / h)
            .round()
            .clamp(0.0, (s.len() - 1) as f64) as usize;
        let e = (r.q2_enc - s[i].q2).abs().to_degrees();
        max = max.max(e);
        sum += e * e;
        n += 1;
    }
    (max, (sum / n.max(1) as f64).sqrt())
}

/// The elbow search's objective: RMS plus maximum elbow tracking error on [0, t_f],
/// degrees. The maximum alone is flat wherever one instant decides it; the RMS moves with
/// every sample.
fn elbow_objective(run: &TestbedRun, tr: &Trajectory) -> f64 {
    let (max, rms) = elbow_error_deg(run, tr);
    max + rms
}

/// Joint `j`'s command and encoder angle from a testbed log, for identification.
fn joint_log(run: &TestbedRun, j: u8) -> Result<identify::ServoLog, PipelineError> {
    let rows = &run.log.rows;
    let t = rows.iter().map(|r| r.t).collect();
    let (c, m) = if j == 1 {
        (
            rows.iter().map(|r| r.q1c).collect(),
            rows.iter().map(|r| r.q1_enc).collect(),
        )
    } else {
        (
            rows.iter().map(|r| r.q2c).collect(),
            rows.iter().map(|r| r.q2_enc).collect(),
        )
    };
    let joint = if j == 1 { "hub" } else { "elbow" };
    identify::ServoLog::new(t, c, m, &format!("testbed {} log", run.strategy))
        .map_err(|error| PipelineError::Log { joint, error })
}

fn evaluate_elbow(
    robot: &Robot,
    tr: &Trajectory,
    hub: &HubMethod,
    method: &'static str,
    elbow: ElbowMethod,
    precomp: &PrecompSettings,
    settings: &TestbedSettings,
) -> Result<ElbowCandidate, PipelineError> {
    let cmd = precompensate(tr, hub, &elbow, precomp)?;
    let run = run_testbed(robot, tr, Strategy::C(cmd.commands), settings).map_err(|error| {
        PipelineError::Testbed {
            stage: "elbow",
            error,
        }
    })?;
    let (max, rms) = elbow_error_deg(&run, tr);
    Ok(ElbowCandidate {
        method,
        elbow,
        elbow_error_deg: run.metrics.max_joint_error_deg[1],
        elbow_rms_error_deg: rms,
        objective: max + rms,
        max_tip_deviation_m: run.metrics.max_tip_deviation_m,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The message as the binary prints it (anyhow's `{:#}`: each error of the source
    /// chain joined by ": ").
    fn chain(e: &dyn std::error::Error) -> String {
        let mut text = e.to_string();
        let mut next = e.source();
        while let Some(inner) = next {
            text = format!("{text}: {inner}");
            next = inner.source();
        }
        text
    }

    #[test]
    fn every_inner_error_is_said_once() {
        let os = || std::io::Error::from(std::io::ErrorKind::PermissionDenied);
        let mut s = PipelineSettings::default();
        s.optimize.knots = 1;
        let plan = s.validate().unwrap_err();
        let cases = [
            (plan, "knots"),
            (
                PipelineError::Testbed {
                    stage: "B",
                    error: crate::testbed::TestbedError::Invalid {
                        field: "settle_time".into(),
                        value: "-1".into(),
                        expected: "0 to 60 s".into(),
                    },
                },
                "settle_time",
            ),
            (
                PipelineError::Write {
                    path: "out/trajectory.csv".into(),
                    error: os(),
                },
                &os().to_string(),
            ),
            (
                PipelineError::Precompensate(crate::precompensate::PrecompError::TooShort(1)),
                "1 samples",
            ),
        ];
        for (e, inner) in cases {
            let shown = chain(&e);
            assert_eq!(shown.matches(inner).count(), 1, "{shown}");
        }
    }

    #[test]
    fn validate_names_the_bad_field_before_any_work() {
        assert!(PipelineSettings::default().validate().is_ok());
        type Spoil = fn(&mut PipelineSettings);
        let cases: [(&str, Spoil); 12] = [
            ("frame_interval", |s| s.frame_interval = 0.0),
            ("hub_iterations", |s| s.hub_iterations = 21),
            ("hub_iteration_tolerance", |s| {
                s.hub_iteration_tolerance = 0.0
            }),
            ("saturation_recovery_s", |s| s.saturation_recovery_s = -1.0),
            ("identified_smoothing_s", |s| {
                s.identified_smoothing_s = Some(f64::NAN)
            }),
            ("servo_model_smoothing_s", |s| {
                s.servo_model_smoothing_s = Some(1e6)
            }),
            ("versine_search.upper[1]", |s| {
                s.versine_search.upper[1] = s.versine_search.lower[1]
            }),
            ("identify.lm.max_evaluations", |s| {
                s.identify.lm.max_evaluations = 0
            }),
            ("precompensate.blend_s", |s| {
                s.precompensate = Some(PrecompSettings {
                    blend_s: -1.0,
                    ..PrecompSettings::default()
                })
            }),
            ("testbed.newmark.beta", |s| s.testbed.newmark.beta = 0.0),
            ("testbed.settle_time", |s| s.testbed.settle_time = -1.0),
            ("knots", |s| s.optimize.knots = 1),
        ];
        for (field, spoil) in cases {
            let mut s = PipelineSettings::default();
            spoil(&mut s);
            let e = s.validate().unwrap_err().to_string();
            assert!(e.contains(field), "{field}: {e}");
            // run_pipeline refuses them before it creates anything.
            let dir = tempfile::tempdir().unwrap();
            let r = run_pipeline(&Robot::sandia(), &s, &dir.path().join("out"), &mut |_| {
                rqp::Action::Continue
            });
            assert!(r.is_err());
            assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "{field}");
        }
    }

    #[test]
    fn a_stop_from_the_callback_ends_the_run_and_writes_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let s = PipelineSettings::default();
        let mut events = 0;
        let r = run_pipeline(&Robot::sandia(), &s, &out, &mut |e| {
            events += 1;
            // Stop when the optimizer starts (the modes stage has run).
            match e {
                Event::Started(Stage::Optimize) => rqp::Action::Stop,
                _ => rqp::Action::Continue,
            }
        });
        match r {
            Err(PipelineError::Stopped { stage }) => assert_eq!(stage, Stage::Optimize),
            Err(e) => panic!("expected Stopped, got {e}"),
            Ok(r) => panic!("expected Stopped, got a result (t_f {})", r.optimum.t_f),
        }
        assert_eq!(events, 3, "started modes, finished modes, started optimize");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }
}
