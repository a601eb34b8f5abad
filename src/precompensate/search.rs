//! The automatic search for Eq. (9)'s K_2, Ω, t_0 (the paper iterated by hand).
//!
//! A bounded Nelder–Mead simplex search over a closure that returns the elbow tracking
//! error for given (K_2, Ω, t_0) (on the testbed: run strategy C, measure the error), started
//! from Table 3 (0.006, 5.0, 0.25). Coordinates are scaled by the box, every trial point is
//! clamped into the box, a non-finite objective value counts as +∞, and an error from the
//! closure stops the search and is returned. Standard coefficients: reflection 1,
//! expansion 2, contraction ½, shrink ½. An initial simplex over which the objective does
//! not change is grown (4× per try, up to 64×) instead of being taken for convergence.

use super::elbow::{Versine, PAPER_VERSINE};
use crate::io::{fmt_num, OutOfRange};

/// Settings of [`search_versine`]; defaults documented per field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VersineSearch {
    /// Start. Default: the paper's Table 3, K_2 0.006, Ω 5.0 rad/s, t_0 0.25 s.
    pub start: Versine,
    /// Lower bounds of (K_2, Ω, t_0). Default (−0.05, 0.5 rad/s, −1.0 s).
    pub lower: [f64; 3],
    /// Upper bounds of (K_2, Ω, t_0). Default (0.05, 30 rad/s, 2.0 s).
    pub upper: [f64; 3],
    /// Initial simplex edge along each coordinate. Default (0.004, 1.0 rad/s, 0.1 s).
    pub initial_step: [f64; 3],
    /// Budget of objective evaluations (each is a testbed run; at least the 4 of the
    /// initial simplex are made). Default 60.
    pub max_evaluations: usize,
    /// Stop when the simplex is smaller than this fraction of the box along every axis.
    /// Default 1e-3.
    pub x_tolerance: f64,
    /// Stop when the simplex's objective values agree within this relative spread.
    /// Default 1e-6.
    pub f_tolerance: f64,
}

impl Default for VersineSearch {
    fn default() -> Self {
        VersineSearch {
            start: PAPER_VERSINE,
            lower: [-0.05, 0.5, -1.0],
            upper: [0.05, 30.0, 2.0],
            initial_step: [0.004, 1.0, 0.1],
            max_evaluations: 60,
            x_tolerance: 1e-3,
            f_tolerance: 1e-6,
        }
    }
}

/// Why the search stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SearchStatus {
    /// The simplex shrank below `x_tolerance`, or its values agree within `f_tolerance`.
    Converged,
    /// `max_evaluations` used.
    MaxEvaluations,
    /// The objective had one value over the initial simplex even with its edges 64× the
    /// initial step: nothing to descend (the start, or the best of equals, is returned).
    Flat,
}

/// The best parameters found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SearchResult {
    pub best: Versine,
    /// Objective at `best`.
    pub value: f64,
    /// Objective at the start.
    pub start_value: f64,
    pub evaluations: usize,
    pub status: SearchStatus,
}

impl VersineSearch {
    /// These settings with t_0 kept inside the maneuver: its bounds intersected with
    /// [0, t_f] ([0, t_f] itself if the intersection is empty), the start's t_0 clamped into
    /// them. A t_0 after the end would shape a versine the window never sees.
    pub fn within_maneuver(&self, t_f: f64) -> VersineSearch {
        let mut s = *self;
        if !(t_f.is_finite() && t_f > 0.0) {
            return s;
        }
        let (lo, hi) = (s.lower[2].max(0.0), s.upper[2].min(t_f));
        (s.lower[2], s.upper[2]) = if lo < hi { (lo, hi) } else { (0.0, t_f) };
        s.start.t0 = s.start.t0.clamp(s.lower[2], s.upper[2]);
        s
    }

    /// The one check of the settings, made by [`search_versine`] before any evaluation:
    /// finite bounds with lower < upper, the start inside them, finite initial steps > 0,
    /// tolerances ≥ 0. The error names the field (with the coordinate: 0 K_2, 1 Ω, 2 t_0),
    /// its value and what is accepted.
    pub fn validate(&self) -> Result<(), OutOfRange> {
        let start = [self.start.k2, self.start.omega, self.start.t0];
        for (i, &start) in start.iter().enumerate() {
            let (lo, hi) = (self.lower[i], self.upper[i]);
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(OutOfRange::new(
                    format!("upper[{i}]"),
                    hi,
                    format!(
                        "finite bounds with lower < upper (lower[{i}] = {})",
                        fmt_num(lo)
                    ),
                ));
            }
            if !(lo..=hi).contains(&start) {
                return Err(OutOfRange::new(
                    format!("start[{i}]"),
                    start,
                    format!("{} to {}, inside the bounds", fmt_num(lo), fmt_num(hi)),
                ));
            }
            let step = self.initial_step[i];
            if !(step.is_finite() && step > 0.0) {
                return Err(OutOfRange::new(
                    format!("initial_step[{i}]"),
                    step,
                    "a finite step > 0",
                ));
            }
        }
        for (field, v) in [
            ("x_tolerance", self.x_tolerance),
            ("f_tolerance", self.f_tolerance),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(OutOfRange::new(field, v, "a finite tolerance ≥ 0"));
            }
        }
        Ok(())
    }
}

/// Minimize `objective(K_2, Ω, t_0)` over the box of `s` (see the module doc). Settings
/// that [`VersineSearch::validate`] refuses are an error (converted into `E`) before any
/// evaluation.
pub fn search_versine<E, F>(mut objective: F, s: &VersineSearch) -> Result<SearchResult, E>
where
    F: FnMut(f64, f64, f64) -> Result<f64, E>,
    E: From<OutOfRange>,
{
    s.validate()?;
    let scale: [f64; 3] = std::array::from_fn(|i| s.upper[i] - s.lower[i]);
    // Scaled coordinates u ∈ [0, 1]³.
    let to_x = |u: &[f64; 3]| -> [f64; 3] { std::array::from_fn(|i| s.lower[i] + u[i] * scale[i]) };
    let clamp = |u: [f64; 3]| -> [f64; 3] { u.map(|v| v.clamp(0.0, 1.0)) };
    let mut evals = 0;
    // Past the budget a trial counts as +∞ without running (only non-best points can be
    // replaced by such values, so the best point found is kept).
    let budget = s.max_evaluations.max(4);
    let mut f = |u: &[f64; 3], evals: &mut usize| -> Result<f64, E> {
        if *evals >= budget {
            return Ok(f64::INFINITY);
        }
        let x = to_x(u);
        *evals += 1;
        let v = objective(x[0], x[1], x[2])?;
        Ok(if v.is_finite() { v } else { f64::INFINITY })
    };
    let x0 = [s.start.k2, s.start.omega, s.start.t0];
    let u0 = clamp(std::array::from_fn(|i| (x0[i] - s.lower[i]) / scale[i]));
    let mut simplex: Vec<([f64; 3], f64)> = Vec::with_capacity(4);
    let f0 = f(&u0, &mut evals)?;
    simplex.push((u0, f0));
    let flat = |simplex: &[([f64; 3], f64)]| {
        let (lo, hi) = simplex
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v.1), b.max(v.1))
            });
        (hi - lo).abs() <= s.f_tolerance * lo.abs().max(1e-300)
    };
    // The initial simplex; where the objective does not change over it (a maximum decided
    // elsewhere, say), its edges grow 4× at a time, up to 64×, before the search goes on.
    let mut grow = 1.0;
    loop {
        simplex.truncate(1);
        for i in 0..3 {
            let mut u = u0;
            let step = (grow * s.initial_step[i] / scale[i]).min(0.5);
            // Step inward if the start sits on the upper bound.
            u[i] = if u[i] + step <= 1.0 {
                u[i] + step
            } else {
                u[i] - step
            };
            let u = clamp(u);
            let v = f(&u, &mut evals)?;
            simplex.push((u, v));
        }
        if !flat(&simplex) || grow >= 64.0 || evals + 3 > budget {
            break;
        }
        grow *= 4.0;
    }
    let mut status = if flat(&simplex) {
        SearchStatus::Flat
    } else {
        SearchStatus::MaxEvaluations
    };
    while status == SearchStatus::MaxEvaluations && evals < budget {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        let (best, worst) = (simplex[0].1, simplex[3].1);
        let size = (1..4)
            .flat_map(|j| (0..3).map(move |i| (j, i)))
            .map(|(j, i)| (simplex[j].0[i] - simplex[0].0[i]).abs())
            .fold(0.0, f64::max);
        if size < s.x_tolerance || (worst - best).abs() <= s.f_tolerance * best.abs().max(1e-300) {
            status = SearchStatus::Converged;
            break;
        }
        let centroid: [f64; 3] =
            std::array::from_fn(|i| (0..3).map(|j| simplex[j].0[i]).sum::<f64>() / 3.0);
        let along = |t: f64| {
            clamp(std::array::from_fn(|i| {
                centroid[i] + t * (simplex[3].0[i] - centroid[i])
            }))
        };
        let ur = along(-1.0);
        let fr = f(&ur, &mut evals)?;
        if fr < simplex[0].1 {
            let ue = along(-2.0);
            let fe = f(&ue, &mut evals)?;
            simplex[3] = if fe < fr { (ue, fe) } else { (ur, fr) };
        } else if fr < simplex[2].1 {
            simplex[3] = (ur, fr);
        } else {
            let (uc, fc) = if fr < worst {
                let u = along(-0.5);
                (u, f(&u, &mut evals)?)
            } else {
                let u = along(0.5);
                (u, f(&u, &mut evals)?)
            };
            if fc < worst.min(fr) {
                simplex[3] = (uc, fc);
            } else {
                let ub = simplex[0].0;
                for vertex in simplex.iter_mut().skip(1) {
                    let u: [f64; 3] = std::array::from_fn(|i| ub[i] + 0.5 * (vertex.0[i] - ub[i]));
                    *vertex = (u, f(&u, &mut evals)?);
                }
            }
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    let x = to_x(&simplex[0].0);
    Ok(SearchResult {
        best: Versine {
            k2: x[0],
            omega: x[1],
            t0: x[2],
        },
        value: simplex[0].1,
        start_value: f0,
        evaluations: evals,
        status,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A coupled quadratic bowl with its minimum inside the box at (0.012, 6.5, 0.31).
    fn bowl(k: f64, w: f64, t: f64) -> f64 {
        let (a, b, c) = ((k - 0.012) / 0.004, (w - 6.5) / 1.5, (t - 0.31) / 0.1);
        a * a + b * b + c * c + 0.6 * a * b + 1e-3
    }

    #[test]
    fn finds_an_interior_minimum_from_table_3() {
        let s = VersineSearch {
            max_evaluations: 400,
            x_tolerance: 1e-6,
            f_tolerance: 1e-12,
            ..Default::default()
        };
        let r = search_versine(|k, w, t| Ok::<_, OutOfRange>(bowl(k, w, t)), &s).unwrap();
        assert_eq!(r.status, SearchStatus::Converged);
        assert!((r.best.k2 - 0.012).abs() < 4e-5, "{:?}", r.best);
        assert!((r.best.omega - 6.5).abs() < 1.5e-2, "{:?}", r.best);
        assert!((r.best.t0 - 0.31).abs() < 1e-3, "{:?}", r.best);
        assert!(r.value < 1e-3 + 1e-6 && r.value < r.start_value);
    }

    #[test]
    fn default_budget_improves_and_respects_bounds() {
        // Minimum outside the box in K_2 (0.08 > 0.05): the search ends on the bound.
        let s = VersineSearch::default();
        let f = |k: f64, w: f64, t: f64| {
            let inside = (0..3).all(|i| {
                let x = [k, w, t][i];
                x >= s.lower[i] && x <= s.upper[i]
            });
            assert!(inside, "trial outside the box: {k} {w} {t}");
            Ok::<_, OutOfRange>(((k - 0.08) / 0.01).powi(2) + bowl(0.012, w, t))
        };
        let r = search_versine(f, &s).unwrap();
        assert!(r.evaluations <= 60);
        assert!(r.best.k2 > 0.045 && r.best.k2 <= 0.05, "{:?}", r.best);
        assert!(
            r.value < 0.25 * r.start_value,
            "{} vs {}",
            r.value,
            r.start_value
        );
    }

    #[test]
    fn an_objective_error_stops_the_search() {
        let mut n = 0;
        let r = search_versine(
            |_, _, _| {
                n += 1;
                if n == 6 {
                    Err(OutOfRange::new("testbed", 6.0, "a run that works"))
                } else {
                    Ok(1.0 / n as f64)
                }
            },
            &VersineSearch::default(),
        );
        assert_eq!(r.unwrap_err().field, "testbed");
        assert_eq!(n, 6);
    }

    /// Bad settings are an error naming the field before any evaluation, never a panic.
    #[test]
    fn bad_settings_are_an_error_before_any_evaluation() {
        type Spoil = fn(&mut VersineSearch);
        let cases: [(&str, Spoil); 5] = [
            ("upper[1]", |s| s.upper[1] = s.lower[1]),
            ("upper[0]", |s| s.lower[0] = f64::NAN),
            ("start[2]", |s| s.start.t0 = 5.0),
            ("initial_step[1]", |s| s.initial_step[1] = 0.0),
            ("x_tolerance", |s| s.x_tolerance = -1.0),
        ];
        for (field, spoil) in cases {
            let mut s = VersineSearch::default();
            spoil(&mut s);
            let mut n = 0;
            let e = search_versine(
                |_, _, _| {
                    n += 1;
                    Ok::<_, OutOfRange>(1.0)
                },
                &s,
            )
            .unwrap_err();
            assert_eq!(e.field, field, "{e}");
            assert!(e.to_string().contains("accepted"), "{e}");
            assert_eq!(n, 0);
        }
    }

    #[test]
    fn a_flat_start_grows_the_simplex_instead_of_stopping() {
        // Flat within 2 rad/s of the start's Ω, descending beyond (a maximum decided
        // elsewhere until the versine's frequency moves far enough).
        let f = |_k: f64, w: f64, _t: f64| {
            Ok::<_, OutOfRange>(1.0 - 0.1 * ((w - 5.0).abs() - 2.0).max(0.0))
        };
        let r = search_versine(f, &VersineSearch::default()).unwrap();
        assert_ne!(r.status, SearchStatus::Flat);
        assert!(r.value < 0.5, "{r:?}");
        // A constant objective is reported as flat, after the initial simplex and its three
        // enlargements (4 + 3·3 evaluations), not as converged.
        let r = search_versine(
            |_, _, _| Ok::<_, OutOfRange>(2.0),
            &VersineSearch::default(),
        )
        .unwrap();
        assert_eq!(r.status, SearchStatus::Flat);
        assert_eq!(r.evaluations, 13);
        assert_eq!(r.value, 2.0);
    }
}
