//! The report on a synthetic output folder: every figure drawn (PNG and SVG, non-blank),
//! the page self-contained with the tables beside the paper's, and missing or bad inputs
//! turned into notes rather than failures.
#![cfg(feature = "plot")]

mod report_support;

use flexslew::report::{summary_table, write_report, Loaded, ReportSettings, RunData};
use std::path::Path;

const FIGURES: [&str; 14] = [
    "fig03_hub_torque",
    "fig04_elbow_torque",
    "fig05_hub_angle",
    "fig06_elbow_angle",
    "fig07_tip_deviation",
    "fig07b_tip_paths",
    "fig08_hub_identification",
    "fig09_hub_precompensated",
    "fig10_elbow_precompensated",
    "fig11_hub_tracking_C",
    "fig12_elbow_tracking_C",
    "modes",
    "residual_vibration",
    "convergence",
];

/// Standard deviation of the luminance of an RGB(A) PNG, and the fraction of non-white pixels.
fn png_stats(path: &Path) -> (u32, u32, f64, f64) {
    let decoder = png::Decoder::new(std::fs::File::open(path).unwrap());
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let ch = info.color_type.samples();
    let px: Vec<f64> = buf[..info.buffer_size()]
        .chunks(ch)
        .map(|p| 0.299 * p[0] as f64 + 0.587 * p[1] as f64 + 0.114 * p[2] as f64)
        .collect();
    let mean = px.iter().sum::<f64>() / px.len() as f64;
    let var = px.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / px.len() as f64;
    let ink = px.iter().filter(|v| **v < 250.0).count() as f64 / px.len() as f64;
    (info.width, info.height, var.sqrt(), ink)
}

/// With FLEXSLEW_REPORT_KEEP=DIR set, copy the rendered folder there to look at.
fn keep(src: &Path) {
    let Ok(dst) = std::env::var("FLEXSLEW_REPORT_KEEP") else {
        return;
    };
    let dst = Path::new(&dst);
    std::fs::create_dir_all(dst.join("figures")).unwrap();
    for sub in ["", "figures"] {
        for e in std::fs::read_dir(src.join(sub)).unwrap() {
            let p = e.unwrap().path();
            if p.is_file() {
                std::fs::copy(&p, dst.join(sub).join(p.file_name().unwrap())).unwrap();
            }
        }
    }
}

#[test]
fn full_folder_renders_every_figure_and_table() {
    let dir = tempfile::tempdir().unwrap();
    report_support::write_folder(dir.path());
    let out = write_report(dir.path(), &ReportSettings::default()).unwrap();
    keep(dir.path());
    assert!(out.notes.is_empty(), "{:?}", out.notes);
    assert_eq!(out.animations, vec!["optimal".to_string(), "C".to_string()]);
    let names: Vec<&str> = out.figures.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, FIGURES);
    for f in &out.figures {
        assert!(f.note.is_none(), "{}: {:?}", f.name, f.note);
        let png = f.png.as_ref().unwrap();
        let (w, h, sd, ink) = png_stats(png);
        assert!(w >= 900 && h >= 500, "{}: {w}x{h}", f.name);
        // A blank or single-colour image has sd 0 and no ink; a chart has axes, text, curves.
        assert!(
            sd > 15.0 && ink > 0.02 && ink < 0.6,
            "{}: sd {sd:.1}, ink {ink:.3}",
            f.name
        );
        let svg = std::fs::read_to_string(f.svg.as_ref().unwrap()).unwrap();
        assert!(
            svg.starts_with("<svg") && svg.contains(&f.title),
            "{}",
            f.name
        );
        assert!(
            svg.contains("time t, s")
                || svg.contains("tip x, m")
                || svg.contains("arc length")
                || svg.contains("t − t_f, s")
                || svg.contains("iteration (all phases"),
            "{}",
            f.name
        );
    }
    let html = std::fs::read_to_string(&out.html).unwrap();
    // Self-contained: no external resources, one inline script.
    for bad in ["src=\"http", "href=\"http", "<link", "src=\"//", "@import"] {
        assert!(!html.contains(bad), "page refers outside itself: {bad}");
    }
    assert_eq!(html.matches("<figure id=").count(), 14);
    assert_eq!(html.matches("class=plot").count(), 14);
    assert_eq!(html.matches("<svg class=arm").count(), 2);
    // Tables beside the paper's numbers.
    for s in [
        "1.7211",
        "2583.3",
        "2081.5",
        "4476.8",
        "0.006",
        "&gt; 11 cm",
        "13 cm",
        "&lt; 2.5 cm",
        "within 1.0°",
    ] {
        assert!(html.contains(s), "missing paper value {s}");
    }
    assert!(
        html.contains("0.8850") && html.contains("0.8702"),
        "t_f and rigid bound"
    );
    assert!(
        html.contains("12.00") && html.contains("2.00"),
        "our max deviations in cm"
    );
    assert!(html.contains("1.850"), "mode table");
    assert!(html.contains("id=\"files\"") && html.contains("id=\"comparison\""));
    assert!(
        html.contains("hub clamped, elbow locked"),
        "mode conditions"
    );
    // The animation payload has the frames: 89 for the optimal trajectory.
    let payload = html
        .split("id=\"anim-data\">")
        .nth(1)
        .unwrap()
        .split("</script>")
        .next()
        .unwrap();
    let v: serde_json::Value = serde_json::from_str(payload).unwrap();
    assert_eq!(v[0]["t"].as_array().unwrap().len(), 89);
    assert_eq!(v[0]["elbow"], 5);
    assert_eq!(v[0]["frames"][0].as_array().unwrap().len(), 22);
}

#[test]
fn summary_table_of_the_folder_fits_80_columns() {
    let dir = tempfile::tempdir().unwrap();
    report_support::write_folder(dir.path());
    let data = RunData::load(dir.path()).unwrap();
    let Loaded::Ok(s) = &data.summary else {
        panic!("summary.json not read")
    };
    let text = summary_table(s);
    for l in text.lines() {
        assert!(l.chars().count() <= 80, "{l}");
    }
    assert!(
        text.contains("0.8850") && text.contains("12.00") && text.contains("1.7211"),
        "{text}"
    );
}

#[test]
fn missing_stages_become_notes() {
    // Only the optimizer ran.
    let full = tempfile::tempdir().unwrap();
    report_support::write_folder(full.path());
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(
        full.path().join("trajectory.csv"),
        dir.path().join("trajectory.csv"),
    )
    .unwrap();
    let out_dir = tempfile::tempdir().unwrap();
    let settings = ReportSettings {
        out_dir: Some(out_dir.path().to_path_buf()),
        png: false,
        ..ReportSettings::default()
    };
    let out = write_report(dir.path(), &settings).unwrap();
    assert!(out.html.starts_with(out_dir.path()));
    let drawn: Vec<&str> = out
        .figures
        .iter()
        .filter(|f| f.note.is_none())
        .map(|f| f.name.as_str())
        .collect();
    assert_eq!(
        drawn,
        [
            "fig03_hub_torque",
            "fig04_elbow_torque",
            "fig05_hub_angle",
            "fig06_elbow_angle",
            "fig07b_tip_paths"
        ]
    );
    let fig11 = out
        .figures
        .iter()
        .find(|f| f.name == "fig11_hub_tracking_C")
        .unwrap();
    assert!(
        fig11
            .note
            .as_ref()
            .unwrap()
            .contains("testbed_C.csv is not in the folder"),
        "{fig11:?}"
    );
    assert!(out.figures.iter().all(|f| f.png.is_none()));
    let html = std::fs::read_to_string(&out.html).unwrap();
    assert!(html.contains("class=missing") && html.contains("Not available"));
    assert!(html.contains("No animation of the optimal trajectory"));

    // An empty folder still gives a page; a garbled log is named with its line.
    let empty = tempfile::tempdir().unwrap();
    std::fs::write(empty.path().join("testbed_A.csv"), "t,q1c\n0,zero\n").unwrap();
    std::fs::write(empty.path().join("summary.json"), "{not json").unwrap();
    let out = write_report(empty.path(), &ReportSettings::default()).unwrap();
    assert!(out.figures.iter().all(|f| f.note.is_some()));
    let notes = out.notes.join("\n");
    assert!(
        notes.contains("testbed_A.csv could not be read") && notes.contains("no column `q1cdot`"),
        "{notes}"
    );
    assert!(notes.contains("summary.json could not be read"), "{notes}");
    assert!(
        !notes.contains(&empty.path().display().to_string()),
        "notes name files, not folders"
    );
    assert!(std::fs::read_to_string(&out.html)
        .unwrap()
        .contains("Missing or unreadable inputs"));

    // A folder without any file of a run: an error naming it and the files looked for.
    let none = tempfile::tempdir().unwrap();
    std::fs::write(none.path().join("notes.txt"), "x").unwrap();
    let e = write_report(none.path(), &ReportSettings::default()).unwrap_err();
    let e = e.to_string();
    assert!(
        e.contains(&none.path().display().to_string()) && e.contains("trajectory.csv"),
        "{e}"
    );
    assert!(!none.path().join("report.html").exists());

    // Not a folder: an error naming it.
    let e = write_report(&empty.path().join("nope"), &ReportSettings::default()).unwrap_err();
    assert!(e.to_string().contains("nope"), "{e}");
}

/// The `<tr>` of the page's table row that contains `marker`.
fn row_with<'a>(html: &'a str, marker: &str) -> &'a str {
    let at = html
        .find(marker)
        .unwrap_or_else(|| panic!("no row with {marker}"));
    let start = html[..at].rfind("<tr").unwrap();
    let end = at + html[at..].find("</tr>").unwrap();
    &html[start..end]
}

#[test]
fn run_folder_names_each_method_and_marks_the_papers_claims() {
    let dir = tempfile::tempdir().unwrap();
    report_support::write_full_folder(dir.path());
    let out = write_report(dir.path(), &ReportSettings::default()).unwrap();
    keep(dir.path());
    assert!(out.notes.is_empty(), "{:?}", out.notes);
    let html = std::fs::read_to_string(&out.html).unwrap();

    // Comparison with the paper: C (servo-model inverse) 2.0 cm < 2.5 cm is met, the
    // identified route's 7.3 cm is not; the elbow's 1.12° misses "within 1.0°", the hub's
    // 0.72° meets it; A's 12 cm is of the paper's kind (over 11 cm).
    assert!(html.contains("id=\"comparison\""));
    let mark = |m: &str| {
        let r = row_with(&html, m);
        r.split("data-mark=").nth(1).unwrap()[..4].to_string()
    };
    assert_eq!(mark("max tip deviation, C (servo-model inverse)"), "met>");
    assert_eq!(
        mark("max tip deviation, C by the identified operators"),
        "miss"
    );
    assert_eq!(
        mark("elbow joint tracking, C (servo-model inverse)"),
        "miss"
    );
    assert_eq!(mark("hub joint tracking, C (servo-model inverse)"), "met>");
    assert_eq!(mark("max tip deviation, A"), "alik");
    assert!(row_with(&html, "max tip deviation, B").contains("[0, t_f]"));

    // The strategies table names C's method, lists the other route once, states windows.
    assert!(row_with(&html, "data-strategy=\"C\"").contains("servo-model inverse"));
    assert!(row_with(&html, "data-strategy=\"C_identified\"").contains("not reported as C"));
    assert!(!html.contains("data-strategy=\"C_servo_model\""));
    assert!(row_with(&html, "<tr class=windows>").contains("after t_f"));
    assert!(row_with(&html, "data-strategy=\"C\"").contains("1.12✗"));

    // Table 3: the search that reached its limit is marked, its values not shown as a result.
    let t3 = row_with(&html, "MaxEvaluations");
    assert!(
        t3.contains("class=failed") && t3.contains("class=notresult"),
        "{t3}"
    );
    // Table 2: structure and fit quality beside the coefficients.
    let fit = row_with(&html, "<td class=l>hub, ours</td><td class=l>");
    assert!(
        fit.contains("0.9993") && fit.contains("0.0027") && fit.contains("-30.00, -60.00 (real)"),
        "{fit}"
    );

    // Figs. 9 and 10 draw both routes' commands and say which is C.
    for name in ["fig09_hub_precompensated", "fig10_elbow_precompensated"] {
        let svg = std::fs::read_to_string(dir.path().join(format!("figures/{name}.svg"))).unwrap();
        assert!(
            svg.contains("by the identified operators")
                && svg.contains("by the servo-model inverse"),
            "{name}"
        );
    }
    let fig9 = html
        .split("id=\"fig09_hub_precompensated\"")
        .nth(1)
        .unwrap();
    let cap = fig9
        .split("<figcaption>")
        .nth(1)
        .unwrap()
        .split("</figcaption>")
        .next()
        .unwrap();
    assert!(
        cap.contains("strategy C is the servo-model inverse"),
        "{cap}"
    );

    // The files section lists every file of the folder; provenance hashes the robot file.
    for e in std::fs::read_dir(dir.path()).unwrap() {
        let e = e.unwrap();
        if e.path().is_file() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name != "report.html" {
                assert!(html.contains(&format!("data-file=\"{name}\"")), "{name}");
            }
        }
    }
    let hash = html
        .split("<code class=hash>")
        .nth(1)
        .unwrap()
        .split('<')
        .next()
        .unwrap();
    assert!(
        hash.len() == 64 && hash.chars().all(|c| c.is_ascii_hexdigit()),
        "{hash}"
    );
    assert!(html.contains("href=\"figures/fig07_tip_deviation.svg\""));
    assert!(row_with(&html, "data-file=\"commands_C.csv\"")
        .contains("the same as commands_C_servo_model.csv"));

    // One set of controls for the three testbed animations.
    assert_eq!(html.matches("<svg class=arm").count(), 4);
    assert_eq!(html.matches("class=controls").count(), 2);
    assert_eq!(html.matches("data-group=\"testbed\"").count(), 4);
}
