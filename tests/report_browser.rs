//! report.html in a real headless browser (Debian's chromium): after load the figures and
//! the arm animations are present and drawn, the screenshot is not blank, and the time
//! slider (set through the page's `#t=` fragment) moves the arm; the testbed animations
//! share one slider and do not play by themselves; the comparison with the paper, both
//! routes to strategy C and the files section are on the rendered page.
//!
//! Without chromium the test is skipped with a message, unless CI is set: then a missing
//! browser is a failure.
#![cfg(feature = "plot")]

mod report_support;

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn chromium() -> Option<PathBuf> {
    let candidates = [
        std::env::var("CHROMIUM").unwrap_or_default(),
        "/usr/bin/chromium".into(),
        "/usr/bin/chromium-browser".into(),
    ];
    candidates
        .iter()
        .filter(|c| !c.is_empty())
        .map(PathBuf::from)
        .find(|p| p.is_file())
}

/// Run chromium headless on `url` with `extra` arguments; returns stdout.
fn run_chromium(bin: &Path, url: &str, extra: &[String]) -> String {
    let profile = tempfile::tempdir().unwrap();
    let mut cmd = Command::new(bin);
    cmd.args([
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--disable-quic",
        "--disable-dev-shm-usage",
        "--hide-scrollbars",
        "--virtual-time-budget=5000",
    ])
    .arg(format!("--user-data-dir={}", profile.path().display()))
    .args(extra)
    .arg(url)
    .stdin(Stdio::null())
    .stdout(Stdio::piped())
    .stderr(Stdio::piped());
    let mut child = cmd.spawn().expect("start chromium");
    let stdout = child.stdout.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut { stdout }, &mut s).unwrap();
        s
    });
    let stderr = child.stderr.take().unwrap();
    let err_reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut { stderr }, &mut s);
        s
    });
    let start = Instant::now();
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        if start.elapsed() > Duration::from_secs(180) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("chromium did not finish within 180 s on {url}");
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let out = reader.join().unwrap();
    let err = err_reader.join().unwrap();
    assert!(
        status.success(),
        "chromium failed ({status}) on {url}: {err}"
    );
    out
}

/// The value of attribute `attr` of the first element whose start tag contains `marker`.
fn attr(dom: &str, marker: &str, attr: &str) -> Option<String> {
    let at = dom.find(marker)?;
    let start = dom[..at].rfind('<')?;
    let end = at + dom[at..].find('>')?;
    let tag = &dom[start..end];
    let key = format!("{attr}=\"");
    let i = tag.find(&key)? + key.len();
    Some(tag[i..].split('"').next()?.to_string())
}

fn png_luma(path: &Path) -> (u32, u32, Vec<f64>) {
    let decoder = png::Decoder::new(std::fs::File::open(path).unwrap());
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let ch = info.color_type.samples();
    let px = buf[..info.buffer_size()]
        .chunks(ch)
        .map(|p| 0.299 * p[0] as f64 + 0.587 * p[1] as f64 + 0.114 * p[2] as f64)
        .collect();
    (info.width, info.height, px)
}

fn std_dev(v: &[f64]) -> f64 {
    let m = v.iter().sum::<f64>() / v.len() as f64;
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
}

#[test]
fn report_renders_in_headless_chromium() {
    let Some(bin) = chromium() else {
        let ci = std::env::var("CI")
            .map(|v| !v.is_empty() && v != "0" && v != "false")
            .unwrap_or(false);
        assert!(
            !ci,
            "CI is set but chromium is not installed (apt-get install -y chromium)"
        );
        eprintln!("\n!!!!!!!! SKIPPED report_renders_in_headless_chromium: no chromium found (set CHROMIUM=/path or apt-get install -y chromium) !!!!!!!!\n");
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    report_support::write_full_folder(dir.path());
    let out =
        flexslew::report::write_report(dir.path(), &flexslew::report::ReportSettings::default())
            .unwrap();
    let url = format!("file://{}", out.html.display());

    // DOM after load at two slider times.
    let dom1 = run_chromium(&bin, &format!("{url}#t=0.2"), &["--dump-dom".into()]);
    let dom2 = run_chromium(&bin, &format!("{url}#t=0.7"), &["--dump-dom".into()]);
    for dom in [&dom1, &dom2] {
        assert!(
            dom.contains("data-anim-ready=\"4\""),
            "animations did not start: {}",
            &dom[..dom.len().min(400)]
        );
        assert!(!dom.contains("data-error="), "animation script error");
        assert_eq!(dom.matches("class=\"plot\"").count(), 14, "inline figures");
        // Each inline figure carries drawn curves.
        for part in dom.split("class=\"plot\"").skip(1) {
            let fig = part.split("</figure>").next().unwrap();
            assert!(
                fig.contains("<svg") && fig.matches("<polyline").count() >= 2,
                "a figure without curves"
            );
        }
        let arm = attr(dom, "class=\"arm-links\"", "points").expect("arm polyline");
        assert_eq!(
            arm.split_whitespace().count(),
            11,
            "one vertex per node: {arm}"
        );
        let trace = attr(dom, "class=\"trace\"", "points").unwrap();
        assert!(trace.split_whitespace().count() >= 2);
    }
    let tip = |dom: &str, a: &str| -> f64 {
        attr(dom, "id=\"arm-optimal\"", a).unwrap().parse().unwrap()
    };
    let (t1, t2) = (tip(&dom1, "data-t"), tip(&dom2, "data-t"));
    assert!(
        (t1 - 0.2).abs() < 0.006 && (t2 - 0.7).abs() < 0.006,
        "slider times {t1} {t2}"
    );
    // The tip moves along the line (y from -0.5 to 0.5 m): at 0.2 s and 0.7 s it is far apart.
    let (y1, y2) = (tip(&dom1, "data-tip-y"), tip(&dom2, "data-tip-y"));
    assert!(
        y2 - y1 > 0.3,
        "the arm did not move with the slider: tip y {y1} -> {y2}"
    );
    // One slider for the testbed runs: every one of them is drawn at the fragment's time.
    for (dom, t) in [(&dom1, 0.2), (&dom2, 0.7)] {
        let group: f64 = attr(dom, "id=\"controls-testbed\"", "data-t")
            .expect("shared testbed controls")
            .parse()
            .unwrap();
        assert!(
            (group - t).abs() < 1e-9,
            "shared slider at {group}, not {t}"
        );
        for s in ["A", "B", "C"] {
            let ts: f64 = attr(dom, &format!("id=\"arm-{s}\""), "data-t")
                .unwrap()
                .parse()
                .unwrap();
            assert!((ts - t).abs() < 0.006, "arm {s} at {ts}, slider at {t}");
        }
        let testbed = dom.split("id=\"group-testbed\"").nth(1).unwrap();
        assert_eq!(testbed.matches("class=\"slider\"").count(), 1, "one slider");
    }
    // Nothing plays by itself: after 5 s of page time without a fragment every arm is at t = 0.
    let dom0 = run_chromium(&bin, &url, &["--dump-dom".into()]);
    for s in ["optimal", "A", "B", "C"] {
        assert_eq!(
            attr(&dom0, &format!("id=\"arm-{s}\""), "data-t").as_deref(),
            Some("0.0000"),
            "arm {s} moved without a click"
        );
    }
    // The comparison with the paper (marks drawn), both routes to C, the files section.
    let section = |id: &str| -> String {
        let at = dom1
            .find(&format!("id=\"{id}\""))
            .unwrap_or_else(|| panic!("no section {id}"));
        dom1[at..].split("</section>").next().unwrap().to_string()
    };
    let cmp = section("comparison");
    assert!(
        cmp.contains("data-mark=\"met\"") && cmp.contains("data-mark=\"missed\""),
        "comparison marks"
    );
    assert!(cmp.contains("over 11 cm") && cmp.contains("within 1.0°"));
    let strategies = section("strategies");
    assert!(
        strategies.contains("servo-model inverse") && strategies.contains("identified operators"),
        "both routes to C"
    );
    let files = section("files");
    for f in [
        "trajectory.csv",
        "testbed_C_identified.csv",
        "commands_C_servo_model.csv",
        "robot.toml",
    ] {
        assert!(
            files.contains(&format!("data-file=\"{f}\"")),
            "files section lacks {f}"
        );
    }
    // The optimizer's convergence figure, drawn from optimize.json's history, and the
    // provenance row of the command line.
    assert!(dom1.contains("id=\"convergence\""), "convergence figure");
    assert!(files.contains("command line"), "provenance");
    let arm1 = attr(&dom1, "class=\"arm-links\"", "points").unwrap();
    let arm2 = attr(&dom2, "class=\"arm-links\"", "points").unwrap();
    assert_ne!(arm1, arm2);

    // The bending factor magnifies the links' deflection, not the tip's position.
    let dom_f1 = run_chromium(&bin, &format!("{url}#t=0.2&f=1"), &["--dump-dom".into()]);
    assert_eq!(
        attr(&dom_f1, "id=\"arm-optimal\"", "data-factor").as_deref(),
        Some("1")
    );
    assert_eq!(tip(&dom_f1, "data-tip-x"), tip(&dom1, "data-tip-x"));
    assert_ne!(
        attr(&dom_f1, "class=\"arm-links\"", "points").unwrap(),
        arm1,
        "factor had no effect"
    );

    // Screenshot: not blank, and the animation area (near the top) drawn.
    let shot_dir = tempfile::tempdir().unwrap();
    let shot = shot_dir.path().join("page.png");
    run_chromium(
        &bin,
        &format!("{url}#t=0.5"),
        &[
            format!("--screenshot={}", shot.display()),
            "--window-size=1280,4000".into(),
        ],
    );
    if let Ok(keep) = std::env::var("FLEXSLEW_REPORT_KEEP") {
        let _ = std::fs::create_dir_all(&keep);
        std::fs::copy(&shot, Path::new(&keep).join("screenshot.png")).unwrap();
    }
    let (w, h, px) = png_luma(&shot);
    assert_eq!((w, h), (1280, 4000));
    let sd = std_dev(&px);
    let ink = px.iter().filter(|v| **v < 200.0).count() as f64 / px.len() as f64;
    assert!(
        sd > 20.0 && ink > 0.01,
        "screenshot looks blank: sd {sd:.1}, ink {ink:.4}"
    );
    // Rows are not all one colour in each quarter of the page (content all the way down).
    for q in 0..4 {
        let rows = &px[(q * h as usize / 4) * w as usize..((q + 1) * h as usize / 4) * w as usize];
        assert!(
            std_dev(rows) > 10.0,
            "quarter {q} of the screenshot is blank"
        );
    }
}
