//! The "Files" section: every file of the output folder with its columns and units, links
//! to the figures, and the provenance of the page (flexslew version, date, command line,
//! a SHA-256 of the robot file).

use super::data::RunData;
use super::html::esc;
use super::ReportSettings;
use std::fmt::Write;

const LOG_COLUMNS: &str = "t (s); q1c, q2c (rad) and q1cdot, q2cdot (rad/s): the commands; \
     q1_enc, q2_enc (rad): encoders; q1dot_tach, q2dot_tach (rad/s): tachometers; tau1, tau2 \
     (N·m): motor torques after saturation; q1_true, q2_true (rad): true joint angles; tip_x, \
     tip_y (m): true tip position. 1 row per control period.";

const COMMAND_COLUMNS: &str =
    "t (s); q1c, q2c (rad): commanded joint angles θ_c; q1cdot, q2cdot (rad/s): their rates.";

/// What a file of the folder holds and its columns (or keys) with units.
pub(crate) fn describe(name: &str) -> Option<(String, &'static str)> {
    let strategy = |rest: &str| match rest {
        "A" => "strategy A (optimal torques, open loop)".to_string(),
        "B" => "strategy B (PD servos on q*)".to_string(),
        "C" => "strategy C as reported".to_string(),
        "C_identified" => "strategy C by the identified operators (Eq. 7–9)".to_string(),
        "C_servo_model" => "strategy C by the servo-model inverse".to_string(),
        "hub" => "the hub precompensated alone (elbow on q₂*)".to_string(),
        other => format!("run “{other}”"),
    };
    let d = match name {
        "trajectory.csv" => (
            "The minimum-time trajectory re-simulated at 1 kHz (zero torque after t_f).".into(),
            "t (s); tau1, tau2 (N·m): torques of Eq. (2); q1, q2 (rad): hub and elbow angles; \
             q1dot, q2dot (rad/s); q1ddot, q2ddot (rad/s²); tip_x, tip_y (m).",
        ),
        "optimize.json" => (
            "The optimizer's result.".into(),
            "converged, feasible, status, rest, t_f and rigid_bound_t_f (s), iterations, \
             solve_seconds (s), final_tip_error_m (m), final_joint_rates (rad/s), \
             final_joint_accels (rad/s²), path_rms_m and path_max_m (m, on [0, t_f]), \
             residual_vibration_m (m, after t_f), constraints (name, value), violations, \
             shape, work (counts, s), search, rqp_status, rqp_iterations, history (every \
             iteration: iteration, phase, t_f in s, violation, optimality, step, gain in s; \
             the convergence figure).",
        ),
        "decision.json" => (
            "The optimal decision vector.".into(),
            "t_f (s), knots_hub and knots_elbow (rad: the knots of α₁, α₂ of Eq. 2), x.",
        ),
        "summary.json" => (
            "The run's figures of merit and identified operators (the tables of this page).".into(),
            "t_f, rigid_bound_t_f (s); strategies: max_tip_deviation_m, rms_tip_deviation_m \
             (m, on [0, t_f]), final_tip_error_m (m, at t_f), residual_vibration_m (m, after \
             t_f), max_joint_error_deg (deg, on [0, t_f]), saturation_s (s); C_method; hub_tf \
             (K, n0, d1, d0, poles, zero, dc_gain, nrmse, r2, window_s in s); elbow (K2, \
             Omega in rad/s, t0 in s, window_s, search, candidates, method); paper; \
             stage_seconds (s).",
        ),
        "modes.json" => (
            "Natural frequencies and mode shapes of the linearized arm.".into(),
            "frequencies_hz (Hz), shapes (nodal slope angles, rad per unit amplitude), node_s \
             (m), condition.",
        ),
        "robot.toml" => (
            "The robot that was run, in full (reads back to the same robot).".into(),
            "SI units throughout (m, kg, s, N·m, rad); see the robot-file format.",
        ),
        "report.html" => ("This page.".into(), "—"),
        _ => {
            if let Some(r) = name
                .strip_prefix("testbed_")
                .and_then(|r| r.strip_suffix(".csv"))
            {
                (format!("Servo log of {}.", strategy(r)), LOG_COLUMNS)
            } else if let Some(r) = name
                .strip_prefix("testbed_")
                .and_then(|r| r.strip_suffix(".json"))
            {
                (
                    format!("Metrics of {}.", strategy(r)),
                    "strategy and the metrics of summary.json's strategies.",
                )
            } else if let Some(r) = name
                .strip_prefix("commands_")
                .and_then(|r| r.strip_suffix(".csv"))
            {
                (
                    format!("Joint commands of {}.", strategy(r)),
                    COMMAND_COLUMNS,
                )
            } else if name == "commands.csv" {
                ("Precompensated joint commands.".into(), COMMAND_COLUMNS)
            } else if let Some(r) = name
                .strip_prefix("nodes_")
                .and_then(|r| r.strip_suffix(".csv"))
            {
                (
                    format!(
                        "Node positions for the animation of {}.",
                        if r == "optimal" {
                            "the optimal trajectory (design model)".to_string()
                        } else {
                            strategy(r)
                        }
                    ),
                    "t (s); x0, y0, x1, y1, … (m): every node from the hub to the tip.",
                )
            } else {
                return None;
            }
        }
    };
    Some(d)
}

/// For strategy C's files, the route file with the same bytes (the route reported as C).
fn same_as(d: &RunData, name: &str, bytes: u64) -> Option<String> {
    let (stem, ext) = name.rsplit_once('.')?;
    if stem != "commands_C" && stem != "testbed_C" {
        return None;
    }
    let mine = std::fs::read(d.dir.join(name)).ok()?;
    d.files
        .iter()
        .filter(|(n, b)| *b == bytes && n != name)
        .map(|(n, _)| n)
        .find(|n| {
            n.strip_prefix(stem)
                .and_then(|r| r.strip_suffix(ext))
                .is_some_and(|r| r.starts_with('_'))
                && std::fs::read(d.dir.join(n.as_str())).ok().as_ref() == Some(&mine)
        })
        .cloned()
}

/// SHA-256 of `data` as 64 hex digits (FIPS 180-4).
pub(crate) fn sha256_hex(data: &[u8]) -> String {
    const K: [u32; 64] = [
        0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4,
        0xab1c5ed5, 0xd807aa98, 0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe,
        0x9bdc06a7, 0xc19bf174, 0xe49b69c1, 0xefbe4786, 0x0fc19dc6, 0x240ca1cc, 0x2de92c6f,
        0x4a7484aa, 0x5cb0a9dc, 0x76f988da, 0x983e5152, 0xa831c66d, 0xb00327c8, 0xbf597fc7,
        0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967, 0x27b70a85, 0x2e1b2138, 0x4d2c6dfc,
        0x53380d13, 0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85, 0xa2bfe8a1, 0xa81a664b,
        0xc24b8b70, 0xc76c51a3, 0xd192e819, 0xd6990624, 0xf40e3585, 0x106aa070, 0x19a4c116,
        0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a, 0x5b9cca4f, 0x682e6ff3,
        0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7,
        0xc67178f2,
    ];
    let mut h: [u32; 8] = [
        0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a, 0x510e527f, 0x9b05688c, 0x1f83d9ab,
        0x5be0cd19,
    ];
    let mut msg = data.to_vec();
    let bits = (data.len() as u64).wrapping_mul(8);
    msg.push(0x80);
    while msg.len() % 64 != 56 {
        msg.push(0);
    }
    msg.extend_from_slice(&bits.to_be_bytes());
    for block in msg.chunks(64) {
        let mut w = [0u32; 64];
        for (i, c) in block.chunks(4).enumerate() {
            w[i] = u32::from_be_bytes([c[0], c[1], c[2], c[3]]);
        }
        for i in 16..64 {
            let s0 = w[i - 15].rotate_right(7) ^ w[i - 15].rotate_right(18) ^ (w[i - 15] >> 3);
            let s1 = w[i - 2].rotate_right(17) ^ w[i - 2].rotate_right(19) ^ (w[i - 2] >> 10);
            w[i] = w[i - 16]
                .wrapping_add(s0)
                .wrapping_add(w[i - 7])
                .wrapping_add(s1);
        }
        let mut v = h;
        for i in 0..64 {
            let s1 = v[4].rotate_right(6) ^ v[4].rotate_right(11) ^ v[4].rotate_right(25);
            let ch = (v[4] & v[5]) ^ (!v[4] & v[6]);
            let t1 = v[7]
                .wrapping_add(s1)
                .wrapping_add(ch)
                .wrapping_add(K[i])
                .wrapping_add(w[i]);
            let s0 = v[0].rotate_right(2) ^ v[0].rotate_right(13) ^ v[0].rotate_right(22);
            let maj = (v[0] & v[1]) ^ (v[0] & v[2]) ^ (v[1] & v[2]);
            let t2 = s0.wrapping_add(maj);
            v = [
                t1.wrapping_add(t2),
                v[0],
                v[1],
                v[2],
                v[3].wrapping_add(t1),
                v[4],
                v[5],
                v[6],
            ];
        }
        for (a, b) in h.iter_mut().zip(v) {
            *a = a.wrapping_add(b);
        }
    }
    h.iter().map(|x| format!("{x:08x}")).collect()
}

/// The UTC date and time of `secs` seconds after 1970-01-01, as "YYYY-MM-DD HH:MM UTC".
pub(crate) fn utc(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    // Civil date from the day count (proleptic Gregorian calendar).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02} {:02}:{:02} UTC",
        rem / 3600,
        (rem % 3600) / 60
    )
}

/// The section.
pub(crate) fn section(
    o: &mut String,
    d: &RunData,
    settings: &ReportSettings,
    figures: &[(String, String)],
) {
    let _ = writeln!(
        o,
        "<section id=\"files\"><h2>Files</h2><p class=small>Every number on this page comes \
         from a file of the output folder; angles in files are radians, all values SI \
         (the page shows degrees and cm where it says so).</p>"
    );
    let _ = writeln!(
        o,
        "<div class=scroll><table class=files><tr><th class=l>file</th><th>bytes</th>\
         <th class=l>what it holds</th><th class=l>columns or keys, units</th></tr>"
    );
    for (name, bytes) in &d.files {
        let (mut what, cols) =
            describe(name).unwrap_or_else(|| ("Not written by flexslew run.".into(), "—"));
        if let Some(twin) = same_as(d, name, *bytes) {
            what.push_str(&format!(" Byte for byte the same as {twin}."));
        }
        let _ = writeln!(
            o,
            "<tr data-file=\"{n}\"><td class=l><a href=\"{n}\"><code>{n}</code></a></td><td>{bytes}</td>\
             <td class=l>{}</td><td class=l>{}</td></tr>",
            esc(&what),
            esc(cols),
            n = esc(name)
        );
    }
    let _ = writeln!(o, "</table></div>");
    if !figures.is_empty() {
        let _ = writeln!(
            o,
            "<p>Figures (folder <code>figures/</code>):</p><ul class=figlist>"
        );
        for (name, title) in figures {
            let mut links = Vec::new();
            if settings.png {
                links.push(format!(
                    "<a href=\"figures/{0}.png\">{0}.png</a>",
                    esc(name)
                ));
            }
            if settings.svg {
                links.push(format!(
                    "<a href=\"figures/{0}.svg\">{0}.svg</a>",
                    esc(name)
                ));
            }
            let _ = writeln!(o, "<li>{} — {}</li>", esc(title), links.join(", "));
        }
        let _ = writeln!(o, "</ul>");
    }
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let robot = match &d.robot_toml {
        Some(t) => format!(
            "<code>robot.toml</code> SHA-256 <code class=hash>{}</code>",
            sha256_hex(t.as_bytes())
        ),
        None => "no robot.toml in the folder".into(),
    };
    let _ = writeln!(
        o,
        "<h3>Provenance</h3><table class=prov>\
         <tr><td class=l>written by</td><td class=l>flexslew {}</td></tr>\
         <tr><td class=l>date</td><td class=l>{}</td></tr>\
         <tr><td class=l>command line</td><td class=l>{}</td></tr>\
         <tr><td class=l>robot file</td><td class=l>{robot}</td></tr></table></section>",
        env!("CARGO_PKG_VERSION"),
        utc(now),
        settings
            .command_line
            .as_deref()
            .map_or("not recorded".into(), |c| format!(
                "<code>{}</code>",
                esc(c)
            )),
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sha256_known_vectors() {
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
        assert_eq!(
            sha256_hex(b""),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
        );
        // Two blocks.
        assert_eq!(
            sha256_hex(b"abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1"
        );
    }

    #[test]
    fn utc_dates() {
        assert_eq!(utc(0), "1970-01-01 00:00 UTC");
        assert_eq!(utc(951_782_400), "2000-02-29 00:00 UTC");
        assert_eq!(utc(1_700_000_000), "2023-11-14 22:13 UTC");
    }

    #[test]
    fn every_run_file_is_described() {
        for f in [
            "trajectory.csv",
            "optimize.json",
            "summary.json",
            "modes.json",
            "robot.toml",
            "testbed_C_identified.csv",
            "commands_C_servo_model.csv",
            "nodes_optimal.csv",
        ] {
            assert!(describe(f).is_some(), "{f}");
        }
        assert!(describe("notes.txt").is_none());
    }
}
