//! The paper's step repeated on the measured error: run the commands, compare the encoder
//! angles with the desired ones, and add the inverse of the identified operator (Eq. 7)
//! applied to the low-passed error,
//!
//! u_{k+1} = u_k + γ G⁻¹ F (θ_d − θ_m,k),
//!
//! F a zero-phase Gaussian low-pass of standard deviation σ, γ a gain ≤ 1. Identifying an
//! operator and inverting it once leaves the error of the operator's misfit (the arm's load
//! on the joint changes with the motion, so an operator fitted on one run describes the next
//! one only roughly); used on the error, the same operator's misfit only slows the
//! iteration: its fixed point is θ_m = θ_d within F's band, whatever the operator, as long as
//! |1 − γ G_true/G| < 1 there. F keeps the correction out of the arm's flexible modes, where
//! a second-order operator's phase is wrong and the iteration would grow. This is iterative
//! learning control with the identified operator as its learning operator.
//!
//! The elbow is corrected only inside its active window (blended as Eq. 9 is); where its
//! operator is not usable the correction is γ F e itself (a unit operator), and the result
//! says so. A joint without any correction keeps its command.

use super::hub;
use super::PrecompError;
use crate::commands::JointCommands;
use crate::identify::TransferFunction;
use crate::io::{check_range, OutOfRange};

/// Settings of the learning iterations; defaults documented per field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LearnSettings {
    /// Runs with corrected commands (0 to 50). Default 10.
    pub iterations: usize,
    /// γ, the share of the inverse's correction applied per run (0 < γ ≤ 1). Default 0.5
    /// (measured on the default line: γ = 1 with σ = 0.02 s grows, `docs/identification.md`).
    pub gain: f64,
    /// σ of the Gaussian low-pass F of the error, s (0.001 to 0.5). Default 0.05 (a −3 dB
    /// frequency of about 3.7 Hz, below the arm's first flexible modes).
    pub smoothing_s: f64,
    /// The commands are extended by this long after the trajectory's end (the desired
    /// angles held), s (0 to 10): the correction also acts while the arm settles.
    /// Default 1.0.
    pub extend_s: f64,
    /// Width of the ramps blending the elbow's correction into its active window, s.
    /// Default 0.05 (as Eq. 9's).
    pub blend_s: f64,
}

impl Default for LearnSettings {
    fn default() -> Self {
        LearnSettings {
            iterations: 10,
            gain: 0.5,
            smoothing_s: 0.05,
            extend_s: 1.0,
            blend_s: 0.05,
        }
    }
}

impl LearnSettings {
    /// Check every field; the error names the field, its value and the accepted range.
    pub fn validate(&self) -> Result<(), OutOfRange> {
        if self.iterations > 50 {
            return Err(OutOfRange::new(
                "iterations",
                self.iterations as f64,
                "0 to 50 runs",
            ));
        }
        if !(self.gain > 0.0 && self.gain <= 1.0) {
            return Err(OutOfRange::new("gain", self.gain, "0 < gain ≤ 1"));
        }
        check_range("smoothing_s", self.smoothing_s, 1e-3, 0.5, "s")?;
        check_range("extend_s", self.extend_s, 0.0, 10.0, "s")?;
        if !(self.blend_s.is_finite() && self.blend_s > 0.0) {
            return Err(OutOfRange::new(
                "blend_s",
                self.blend_s,
                "a finite ramp width > 0 s",
            ));
        }
        Ok(())
    }
}

/// The correction operator of one joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Learner {
    /// No correction: the command is kept.
    None,
    /// G⁻¹ of an identified operator.
    Inverse(TransferFunction),
    /// The unit operator (the error itself, low-passed): for a joint whose operator could
    /// not be identified.
    Unit,
}

/// `commands` extended by `extra_s` after their end, the last angle held at rest.
pub fn extend(commands: &JointCommands, extra_s: f64) -> JointCommands {
    let mut out = commands.clone();
    let s = &commands.samples;
    if s.len() < 2 {
        return out;
    }
    let h = s[1].t - s[0].t;
    let mut last = s[s.len() - 1];
    last.q1cdot = 0.0;
    last.q2cdot = 0.0;
    let t_end = last.t;
    for k in 1..=(extra_s / h).round() as usize {
        out.samples.push(crate::commands::CommandSample {
            t: t_end + k as f64 * h,
            ..last
        });
    }
    out
}

/// One learning step on `commands` (uniform grid): `error[j][i]` = θ_d − θ_m of joint j at
/// the command's sample i (the same length as the commands). The elbow's correction is
/// blended into `elbow_window` (none outside it; no window: no elbow correction).
pub fn learning_step(
    commands: &mut JointCommands,
    error: [&[f64]; 2],
    learners: [Learner; 2],
    elbow_window: Option<(f64, f64)>,
    s: &LearnSettings,
) -> Result<(), PrecompError> {
    s.validate()?;
    let n = commands.samples.len();
    if n < 2 {
        return Err(PrecompError::TooShort(n));
    }
    let h = commands.samples[1].t - commands.samples[0].t;
    for (j, (e, learner)) in error.iter().zip(learners).enumerate() {
        if e.len() != n {
            return Err(PrecompError::Range(OutOfRange::new(
                "error samples",
                e.len() as f64,
                format!("one per command sample ({n})"),
            )));
        }
        if learner == Learner::None || (j == 1 && elbow_window.is_none()) {
            continue;
        }
        let mut es = e.to_vec();
        super::smooth(&mut es, h, s.smoothing_s);
        let ed = difference(&es, h);
        let edd = difference(&ed, h);
        let (du, dud) = match learner {
            Learner::Inverse(tf) => {
                hub::inverse(&tf, h, &es, &ed, &edd).map_err(|error| PrecompError::Tf {
                    which: if j == 0 { "hub" } else { "elbow" },
                    error,
                })?
            }
            _ => (es, ed),
        };
        for (i, c) in commands.samples.iter_mut().enumerate() {
            let (b, bd) = match (j, elbow_window) {
                (0, _) => (1.0, 0.0),
                (_, Some(w)) => super::blend(c.t, w, s.blend_s),
                _ => (0.0, 0.0),
            };
            let (d, dd) = (s.gain * b * du[i], s.gain * (b * dud[i] + bd * du[i]));
            if j == 0 {
                c.q1c += d;
                c.q1cdot += dd;
            } else {
                c.q2c += d;
                c.q2cdot += dd;
            }
        }
    }
    Ok(())
}

/// Central differences (one-sided at the ends) of a history sampled every `h`.
fn difference(v: &[f64], h: f64) -> Vec<f64> {
    let n = v.len();
    (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            (v[b] - v[a]) / ((b - a).max(1) as f64 * h)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::commands::CommandSample;

    /// A joint whose true operator differs from the model by 30 % in gain and 20 % in its
    /// poles: the one-shot inverse of the model misses, the learning iteration with the
    /// same model converges to the desired history (within the low-pass's band).
    #[test]
    fn learning_converges_where_the_one_shot_inverse_misses() {
        let h = 1e-3;
        let truth = TransferFunction {
            k: 2.6,
            n0: 8.0,
            d1: 4.0,
            d0: 20.8,
        };
        let model = TransferFunction {
            k: 2.0,
            n0: 8.0,
            d1: 3.2,
            d0: 16.0,
        };
        let n = 3000;
        // A smooth rest-to-rest desired motion over 1.5 s, then held.
        let qd: Vec<f64> = (0..n)
            .map(|i| {
                let s = (i as f64 * h / 1.5).min(1.0);
                s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
            })
            .collect();
        let run = |c: &JointCommands| {
            let u: Vec<f64> = c.samples.iter().map(|s| s.q1c).collect();
            let ud: Vec<f64> = c.samples.iter().map(|s| s.q1cdot).collect();
            truth.simulate_hermite(h, &u, &ud).unwrap()
        };
        let max_err = |y: &[f64]| {
            y.iter()
                .zip(&qd)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
        };
        let qdd = difference(&qd, h);
        let qddd = difference(&qdd, h);
        let (u0, ud0) = hub::inverse(&model, h, &qd, &qdd, &qddd).unwrap();
        let mut cmd = JointCommands {
            samples: (0..n)
                .map(|i| CommandSample {
                    t: i as f64 * h,
                    q1c: u0[i],
                    q1cdot: ud0[i],
                    q2c: 0.0,
                    q2cdot: 0.0,
                })
                .collect(),
        };
        let one_shot = max_err(&run(&cmd));
        assert!(one_shot > 0.03, "one-shot error {one_shot}");
        let s = LearnSettings {
            gain: 1.0,
            smoothing_s: 0.01,
            ..LearnSettings::default()
        };
        let zero = vec![0.0; n];
        for _ in 0..8 {
            let y = run(&cmd);
            let e: Vec<f64> = qd.iter().zip(&y).map(|(a, b)| a - b).collect();
            learning_step(
                &mut cmd,
                [&e, &zero],
                [Learner::Inverse(model), Learner::None],
                None,
                &s,
            )
            .unwrap();
        }
        let learned = max_err(&run(&cmd));
        // The residual is the low-pass's: a 10 ms Gaussian on a 1.5 s quintic.
        assert!(
            learned < 2e-3,
            "learned error {learned} (one shot {one_shot})"
        );
        assert!(cmd.samples.iter().all(|c| c.q2c == 0.0));
    }

    #[test]
    fn bad_settings_and_sizes_are_named() {
        let mut cmd = extend(
            &JointCommands {
                samples: (0..2)
                    .map(|i| CommandSample {
                        t: i as f64 * 1e-3,
                        q1c: 0.0,
                        q1cdot: 0.0,
                        q2c: 0.0,
                        q2cdot: 0.0,
                    })
                    .collect(),
            },
            0.01,
        );
        assert_eq!(cmd.samples.len(), 12);
        let e = vec![0.0; 3];
        let r = learning_step(
            &mut cmd,
            [&e, &e],
            [Learner::Unit, Learner::None],
            None,
            &LearnSettings::default(),
        );
        assert!(r
            .unwrap_err()
            .to_string()
            .contains("one per command sample"));
        let bad = LearnSettings {
            gain: 0.0,
            ..LearnSettings::default()
        };
        assert!(bad.validate().unwrap_err().to_string().contains("gain"));
    }
}
