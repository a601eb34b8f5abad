//! Node positions for the arm animation: `nodes_<name>.csv`, columns `t,x0,y0,x1,y1,...`
//! (metres, seconds; one row per frame, 10 ms apart is enough).

use super::ReportError;
use std::path::Path;

/// Frames of nodal positions: `positions[k][n]` is node n at `times[k]`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct NodeFrames {
    pub times: Vec<f64>,
    pub positions: Vec<Vec<[f64; 2]>>,
}

fn invalid(path: &str, line: usize, message: String) -> ReportError {
    ReportError::Invalid {
        path: path.into(),
        line,
        message,
    }
}

/// Write `nodes_<name>.csv` (header `t,x0,y0,...`) atomically. Every frame must have the
/// same number (≥ 2) of nodes, times must increase and every value be finite.
pub fn write_nodes_csv(
    path: &Path,
    times: &[f64],
    positions: &[Vec<[f64; 2]>],
) -> Result<(), ReportError> {
    let p = path.display().to_string();
    if times.len() != positions.len() {
        return Err(invalid(
            &p,
            0,
            format!(
                "{} times but {} frames of positions (one frame per time is needed)",
                times.len(),
                positions.len()
            ),
        ));
    }
    let nodes = positions.first().map_or(0, Vec::len);
    if nodes < 2 {
        return Err(invalid(
            &p,
            0,
            format!("{nodes} nodes per frame; at least 2"),
        ));
    }
    for (k, (t, frame)) in times.iter().zip(positions).enumerate() {
        if frame.len() != nodes {
            return Err(invalid(
                &p,
                k + 2,
                format!("frame {k} has {} nodes, frame 0 has {nodes}", frame.len()),
            ));
        }
        if !t.is_finite() || frame.iter().flatten().any(|v| !v.is_finite()) {
            return Err(invalid(&p, k + 2, format!("frame {k}: non-finite value")));
        }
        if k > 0 && *t <= times[k - 1] {
            return Err(invalid(
                &p,
                k + 2,
                format!("time {t} s is not after the previous {} s", times[k - 1]),
            ));
        }
    }
    let text = crate::io::node_frames_csv(times, positions)
        .map_err(|e| invalid(&p, e.row + 1, e.to_string()))?;
    crate::io::write_atomic(path, text.as_bytes())
        .map_err(|e| crate::io::FileError::new("write", path, e).into())
}

impl NodeFrames {
    /// Write as `nodes_<name>.csv` (see [`write_nodes_csv`]).
    pub fn write_csv(&self, path: &Path) -> Result<(), ReportError> {
        write_nodes_csv(path, &self.times, &self.positions)
    }

    /// The frames at least `interval` seconds apart (the first always kept, the last
    /// kept too), e.g. 0.01 to cut a 1 kHz history down for the animation.
    pub fn thinned(&self, interval: f64) -> NodeFrames {
        let mut out = NodeFrames::default();
        let mut next = f64::NEG_INFINITY;
        let last = self.times.len().saturating_sub(1);
        for (k, (t, p)) in self.times.iter().zip(&self.positions).enumerate() {
            if *t >= next - 1e-9 * interval.abs() || k == last {
                out.times.push(*t);
                out.positions.push(p.clone());
                next = t + interval;
            }
        }
        out
    }

    /// Read a nodes file; checks the header, column counts, finite values, increasing time.
    pub fn read_csv(path: &Path) -> Result<NodeFrames, ReportError> {
        let text = crate::io::read_text(path)?;
        Self::from_csv_str(&text, &path.display().to_string())
    }

    /// Parse nodes CSV text; `origin` names the source in messages.
    pub fn from_csv_str(text: &str, origin: &str) -> Result<NodeFrames, ReportError> {
        let mut lines = crate::io::strip_bom(text)
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty());
        let (_, head) = lines
            .next()
            .ok_or_else(|| invalid(origin, 1, "empty file (expected header t,x0,y0,...)".into()))?;
        let cols: Vec<&str> = head.split(',').map(str::trim).collect();
        let ok_head = cols.len() >= 5
            && cols.len() % 2 == 1
            && cols[0] == "t"
            && (1..cols.len()).all(|i| {
                let want = format!("{}{}", if i % 2 == 1 { "x" } else { "y" }, (i - 1) / 2);
                cols[i] == want
            });
        if !ok_head {
            return Err(invalid(
                origin,
                1,
                format!("header `{head}` (expected t,x0,y0,x1,y1,... with at least 2 nodes)"),
            ));
        }
        let nodes = (cols.len() - 1) / 2;
        let mut f = NodeFrames::default();
        for (i, line) in lines {
            let ln = i + 1;
            let mut vals = Vec::with_capacity(cols.len());
            for (k, v) in line.split(',').enumerate() {
                let x = v.trim().parse::<f64>().map_err(|_| {
                    invalid(
                        origin,
                        ln,
                        format!(
                            "column {} (`{}`): `{}` is not a number",
                            k + 1,
                            cols.get(k).unwrap_or(&"?"),
                            crate::io::fmt_text(v.trim())
                        ),
                    )
                })?;
                vals.push(x);
            }
            if vals.len() != cols.len() {
                return Err(invalid(
                    origin,
                    ln,
                    format!("{} values, the header has {}", vals.len(), cols.len()),
                ));
            }
            if vals.iter().any(|v| !v.is_finite()) {
                return Err(invalid(origin, ln, "non-finite value (NaN or inf)".into()));
            }
            if let Some(prev) = f.times.last() {
                if vals[0] <= *prev {
                    return Err(invalid(
                        origin,
                        ln,
                        format!("time {} s is not after the previous {prev} s", vals[0]),
                    ));
                }
            }
            f.times.push(vals[0]);
            f.positions.push(
                (0..nodes)
                    .map(|n| [vals[1 + 2 * n], vals[2 + 2 * n]])
                    .collect(),
            );
        }
        if f.times.is_empty() {
            return Err(invalid(origin, 2, "no data rows".into()));
        }
        Ok(f)
    }

    /// Index j of the inboard elbow node: the first pair of consecutive nodes that coincide
    /// in the first frame (the elbow is two collocated nodes); `None` if there is none.
    pub fn elbow_index(&self) -> Option<usize> {
        let f = self.positions.first()?;
        let scale = f
            .windows(2)
            .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
            .fold(0.0, f64::max);
        f.windows(2)
            .position(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]) <= 1e-6 * scale.max(1e-12))
    }
}

impl NodeFrames {
    /// The node where the arm turns most sharply in the first frame (the elbow of a file
    /// that does not repeat the elbow node); `None` with fewer than 3 nodes.
    pub fn sharpest_turn(&self) -> Option<usize> {
        let f = self.positions.first()?;
        let dir = |a: [f64; 2], b: [f64; 2]| (b[1] - a[1]).atan2(b[0] - a[0]);
        (1..f.len().saturating_sub(1))
            .filter(|&i| f[i] != f[i - 1] && f[i] != f[i + 1])
            .map(|i| {
                let mut d = dir(f[i], f[i + 1]) - dir(f[i - 1], f[i]);
                d = (d + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI)
                    - std::f64::consts::PI;
                (i, d.abs())
            })
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
    }

    /// Node index ranges of the two links' chords for the animation: with a repeated
    /// elbow node j, `[0, j]` and `[j+1, last]`; else split at the sharpest turn.
    pub fn link_ranges(&self) -> Vec<[usize; 2]> {
        let last = self
            .positions
            .first()
            .map_or(0, |f| f.len().saturating_sub(1));
        match (self.elbow_index(), self.sharpest_turn()) {
            (Some(j), _) => vec![[0, j], [j + 1, last]],
            (None, Some(j)) => vec![[0, j], [j, last]],
            _ => vec![[0, last]],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_elbow() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("nodes_x.csv");
        let times = vec![0.0, 0.01, 0.02];
        let frame = |a: f64| {
            vec![
                [0.0, 0.0],
                [0.5 * a.cos(), 0.5 * a.sin()],
                [0.5 * a.cos(), 0.5 * a.sin()],
                [1.0, a],
            ]
        };
        let pos: Vec<_> = times.iter().map(|t| frame(*t)).collect();
        write_nodes_csv(&p, &times, &pos).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(text.starts_with("t,x0,y0,x1,y1,x2,y2,x3,y3\n"), "{text}");
        let back = NodeFrames::read_csv(&p).unwrap();
        assert_eq!(back.times, times);
        assert_eq!(back.positions, pos);
        assert_eq!(back.elbow_index(), Some(1));
        assert_eq!(back.link_ranges(), vec![[0, 1], [2, 3]]);
        // Without the repeated node the elbow is found as the sharpest turn.
        let single = NodeFrames {
            times: vec![0.0],
            positions: vec![vec![
                [0.0, 0.0],
                [0.3, 0.01],
                [0.6, 0.0],
                [0.8, 0.4],
                [1.0, 0.8],
            ]],
        };
        assert_eq!(single.elbow_index(), None);
        assert_eq!(single.link_ranges(), vec![[0, 2], [2, 4]]);
    }

    #[test]
    fn thinning_to_10_ms() {
        let times: Vec<f64> = (0..=1000).map(|i| i as f64 * 1e-3).collect();
        let f = NodeFrames {
            positions: times.iter().map(|t| vec![[0.0, 0.0], [1.0, *t]]).collect(),
            times,
        };
        let g = f.thinned(0.01);
        assert_eq!(g.times.len(), 101);
        assert!((g.times[37] - 0.37).abs() < 1e-12);
        assert_eq!(g.positions[100], vec![[0.0, 0.0], [1.0, 1.0]]);
    }

    #[test]
    fn bad_input_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("n.csv");
        let e = write_nodes_csv(&p, &[0.0], &[vec![[0.0, 0.0]]]).unwrap_err();
        assert!(e.to_string().contains("at least 2"), "{e}");
        let e = write_nodes_csv(&p, &[0.0, 0.0], &[vec![[0.0, 0.0]; 2], vec![[0.0, 0.0]; 2]])
            .unwrap_err();
        assert!(e.to_string().contains("line 3"), "{e}");
        let e = NodeFrames::from_csv_str("t,x0,y0,x1\n", "n").unwrap_err();
        assert!(e.to_string().contains("header"), "{e}");
        let e =
            NodeFrames::from_csv_str("t,x0,y0,x1,y1\n0,0,0,1,0\n0.01,0,0,1\n", "n").unwrap_err();
        assert!(
            e.to_string().contains("line 3") && e.to_string().contains("4 values"),
            "{e}"
        );
        let e = NodeFrames::from_csv_str("t,x0,y0,x1,y1\n0,0,0,1,NaN\n", "n").unwrap_err();
        assert!(e.to_string().contains("non-finite"), "{e}");
    }
}
