//! One case: the robot with the case's values, one optimize, the testbed runs asked for,
//! and the row of `results.csv` (a failure is a row with its status and reason).

use super::overrides;
use super::spec::{Case, Spec};
use crate::testbed::{run_testbed, Strategy, TestbedSettings};

/// A finished case and its row.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseRow {
    pub case: Case,
    /// converged, feasible, infeasible (the optimizer's) or failed (no solve).
    pub status: String,
    pub reason: String,
    /// The row's cells, in the header's order.
    pub cells: Vec<String>,
}

impl CaseRow {
    /// Converged or feasible: the row has a usable trajectory's figures.
    pub fn ok(&self) -> bool {
        self.status == "converged" || self.status == "feasible"
    }
}

fn num(x: f64) -> String {
    if x.is_finite() {
        format!("{x}")
    } else {
        String::new()
    }
}

/// Run one case (on the caller's thread and rayon pool: the sweep gives each worker a
/// pool of one thread); None when `stop` said so during the solve (not written).
pub fn run_case(
    spec: &Spec,
    base: &toml::Table,
    origin: &str,
    case: Case,
    stop: &(dyn Fn() -> bool + Sync),
) -> Option<CaseRow> {
    let mut cells = vec![
        case.index.to_string(),
        num(case.start[0]),
        num(case.start[1]),
        num(case.end[0]),
        num(case.end[1]),
    ];
    cells.extend(case.scalars.iter().map(|x| num(*x)));
    cells.push(case.rest.name().to_string());
    let blank = super::results::RESULT_COLUMNS.len() - 2
        + spec.testbed.len() * super::results::TESTBED_METRICS.len();
    // A case that did not solve: its row with the reason and blank result cells.
    let failed = |mut cells: Vec<String>, case: Case, reason: String| {
        let reason = reason.replace(['\n', '\r'], " ");
        cells.push("failed".into());
        cells.push(reason.clone());
        cells.extend(std::iter::repeat_n(String::new(), blank));
        Some(CaseRow {
            case,
            status: "failed".to_string(),
            reason,
            cells,
        })
    };
    let robot = match overrides::apply(base, origin, &spec.overrides(&case)) {
        Ok(r) => r,
        Err(e) => {
            return failed(cells, case, e.to_string());
        }
    };
    let mut settings = spec.settings.clone();
    settings.rest = case.rest;
    let solved = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        crate::plan::optimize(&robot, &settings, &mut |_| match stop() {
            true => rqp::Action::Stop,
            false => rqp::Action::Continue,
        })
    }));
    if stop() {
        return None;
    }
    let result = match solved {
        Ok(Ok(r)) => r,
        Ok(Err(e)) => {
            return failed(cells, case, e.to_string());
        }
        Err(panic) => {
            let msg = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            return failed(cells, case, format!("internal error: {msg}"));
        }
    };
    let status = result.status.name().to_string();
    let mut reason = result.status.reason().to_string();
    let mut testbed_cells = Vec::new();
    for s in &spec.testbed {
        let strategy = if s == "A" { Strategy::A } else { Strategy::B };
        let tb = TestbedSettings {
            node_log_every: 0,
            ..TestbedSettings::default()
        };
        match (
            result.status.feasible(),
            run_testbed(&robot, &result.trajectory, strategy, &tb),
        ) {
            (true, Ok(run)) => {
                let m = run.metrics;
                testbed_cells.extend(
                    [
                        m.max_tip_deviation_m,
                        m.rms_tip_deviation_m,
                        m.final_tip_error_m,
                        m.residual_vibration_m,
                    ]
                    .map(num),
                );
            }
            (feasible, r) => {
                if !feasible {
                    reason.push_str(&format!("; testbed {s} not run on an infeasible point"));
                } else if let Err(e) = r {
                    reason.push_str(&format!("; testbed {s}: {e}"));
                }
                testbed_cells.extend(std::iter::repeat_n(String::new(), 4));
            }
        }
    }
    let reason = reason.replace(['\n', '\r'], " ");
    cells.push(status.clone());
    cells.push(reason.clone());
    cells.extend(
        [
            result.t_f,
            result.rigid_bound_t_f,
            result.t_f / result.rigid_bound_t_f,
            result.replay_residual_vibration_m,
            result.residual_vibration_m,
            result.path_rms_m,
            result.final_tip_error_m,
        ]
        .map(num),
    );
    cells.push(result.iterations.to_string());
    cells.push(num(result.solve_seconds));
    cells.extend(testbed_cells);
    Some(CaseRow {
        case,
        status,
        reason,
        cells,
    })
}
