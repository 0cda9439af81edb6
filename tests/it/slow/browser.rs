//! The episode viewer in a real browser: Debian's headless `chromium` plays a pair page, and its
//! panels end at the reports (skipped, with a message, where chromium is not installed).

use crate::viewer::{out_dir, page_data, report, two_runs};
use regex::Regex;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn chromium() -> Option<PathBuf> {
    ["/usr/bin/chromium", "/usr/bin/chromium-browser"]
        .iter()
        .map(PathBuf::from)
        .find(|p| p.exists())
}

/// Runs headless chromium on `url` with `extra` flags; returns its standard output.
fn headless(browser: &Path, profile: &Path, extra: &[&str], url: &str) -> String {
    let mut child = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--hide-scrollbars",
            &format!("--user-data-dir={}", profile.display()),
        ])
        .args(extra)
        .arg(url)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("chromium starts");
    let mut stdout = child.stdout.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        std::io::Read::read_to_string(&mut stdout, &mut s).map(|_| s)
    });
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            assert!(status.success(), "chromium {extra:?} {url}: {status}");
            break;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("chromium {extra:?} {url} did not finish in 120 s");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    reader.join().unwrap().unwrap()
}

/// The `data-v` value and the text of the element with id `id`.
fn metric(dom: &str, id: &str) -> (f64, String) {
    let re = Regex::new(&format!(r#"id="{id}"[^>]*data-v="([^"]*)"[^>]*>([^<]*)<"#)).unwrap();
    let c = re
        .captures(dom)
        .unwrap_or_else(|| panic!("no metric {id} in the page"));
    (c[1].parse().unwrap(), c[2].to_string())
}

fn body_attr(dom: &str, name: &str) -> String {
    let re = Regex::new(&format!(r#"<body[^>]*\bdata-{name}="([^"]*)""#)).unwrap();
    re.captures(dom)
        .unwrap_or_else(|| panic!("no data-{name} on <body>"))[1]
        .to_string()
}

#[test]
fn browser_plays_the_page_and_its_panel_ends_at_the_report() {
    let Some(browser) = chromium() else {
        eprintln!("skipped: chromium not installed (apt-get install chromium)");
        return;
    };
    let dir = out_dir("browser");
    let (a, b, page) = two_runs(&dir);
    let url = format!("file://{}", page.display());
    let profile = dir.join("profile");

    // At the end, every figure of both panels is the report's.
    let dom = headless(&browser, &profile, &["--dump-dom"], &format!("{url}#t=end"));
    assert_eq!(body_attr(&dom, "ready"), "true");
    for (p, run) in [a, b].iter().enumerate() {
        let r = report(run);
        let (v, text) = metric(&dom, &format!("p{p}-delivered"));
        assert_eq!(v as u32, r.delivered);
        assert_eq!(text, format!("{} / {}", r.delivered, r.ordered));
        let (v, _) = metric(&dom, &format!("p{p}-distance"));
        assert!(
            (v - r.total_distance_m).abs() < 0.1,
            "{v} vs {}",
            r.total_distance_m
        );
        for (i, d) in r.drones.iter().enumerate() {
            let (kwh, text) = metric(&dom, &format!("p{p}-d{i}-kwh"));
            assert!(
                (kwh - d.end_kwh).abs() < 1e-3,
                "D{i}: {kwh} vs {}",
                d.end_kwh
            );
            assert_eq!(text, format!("{:.2}", d.end_kwh));
            let (m, _) = metric(&dom, &format!("p{p}-d{i}-distance"));
            assert!(
                (m - d.distance_m).abs() < 0.01,
                "D{i}: {m} vs {}",
                d.distance_m
            );
            let (n, _) = metric(&dom, &format!("p{p}-d{i}-delivered"));
            assert_eq!(n as u32, d.deliveries);
        }
    }

    // Two panes at 1,400 px: each map gets most of its pane's width (before the pair
    // layout, about 324 px beside a fixed 330 px panel) and no drone table is clipped.
    let dom = headless(
        &browser,
        &profile,
        &["--window-size=1400,900", "--dump-dom"],
        &format!("{url}#t=end"),
    );
    let map_px: f64 = body_attr(&dom, "map-px").parse().unwrap();
    assert!(
        map_px >= 500.0,
        "maps of {map_px} px in pair mode at 1400 px"
    );
    assert_eq!(body_attr(&dom, "clipped"), "false");

    // Playing: simulated time advances with (virtual) wall time and the panel follows it.
    let dom = headless(
        &browser,
        &profile,
        &["--virtual-time-budget=3000", "--dump-dom"],
        &format!("{url}#autoplay&speed=50"),
    );
    let t: f64 = body_attr(&dom, "time").parse().unwrap();
    let end: f64 = body_attr(&dom, "end").parse().unwrap();
    assert!(t > 30.0 && t < end, "t = {t} of {end}");
    assert_eq!(body_attr(&dom, "playing"), "true");
    assert!(body_attr(&dom, "frames").parse::<u32>().unwrap() >= 10);
    let data = page_data(&std::fs::read_to_string(&page).unwrap());
    let served = |lo: f64, hi: f64| {
        let times: Vec<f64> = data["episodes"][0]["customers"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|c| c["served_s"].as_f64())
            .collect();
        (
            times.iter().filter(|&&s| s <= lo).count(),
            times.iter().filter(|&&s| s <= hi).count(),
        )
    };
    let (lo, hi) = served(t - 0.001, t + 0.001);
    let (shown, _) = metric(&dom, "p0-delivered");
    assert!(
        lo <= shown as usize && shown as usize <= hi,
        "{shown} delivered at {t} s"
    );
    assert!(shown > 0.0 && (shown as u32) < report(&dir.join("gpt_only")).delivered);

    // A screenshot of the first override, for the eye.
    let shot = dir.join("viewer.png");
    headless(
        &browser,
        &profile,
        &[
            &format!("--screenshot={}", shot.display()),
            "--window-size=1600,900",
        ],
        &format!("{url}#t=240&focus=next"),
    );
    let png = std::fs::read(&shot).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert!(png.len() > 30_000, "{} bytes: blank?", png.len());
    eprintln!("screenshot: {}", shot.display());
}

/// The single-episode page (`run --out DIR --view`) gives the map the pane's wide cell at
/// 1,400 and 1,920 px (before, the safety-ledger line took that cell and the map sat in the
/// 330 px panel column).
#[test]
fn the_single_episode_page_gives_the_map_the_wide_cell() {
    let Some(browser) = chromium() else {
        eprintln!("skipped: chromium not installed (apt-get install chromium)");
        return;
    };
    let dir = out_dir("browser_single");
    let (a, _, _) = two_runs(&dir);
    let url = format!("file://{}#t=end", a.join("view.html").display());
    let profile = dir.join("profile");
    for (window, least) in [("1400,900", 600.0), ("1920,1080", 800.0)] {
        let dom = headless(
            &browser,
            &profile,
            &[&format!("--window-size={window}"), "--dump-dom"],
            &url,
        );
        assert_eq!(body_attr(&dom, "ready"), "true");
        let map_px: f64 = body_attr(&dom, "map-px").parse().unwrap();
        assert!(
            map_px >= least,
            "a map of {map_px} px on the single page at {window}"
        );
        assert_eq!(body_attr(&dom, "clipped"), "false");
    }
}
