//! `safegpt plot` and `safegpt report` from the outside, on the three kinds of results folder:
//! a hand-written sweep, a short real comparison and a short real training run.

use crate::common;
use common::{ok, safegpt, temp_dir};

use std::collections::BTreeSet;
use std::path::Path;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The PNG is 960 × 600, mostly white background but with a fair amount drawn on it, in
/// many colours (anti-aliased text and lines).
fn check_png(path: &Path) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (960, 600), "{}", path.display());
    assert_eq!(info.color_type, png::ColorType::Rgb);
    let pixels: Vec<[u8; 3]> = buf[..info.buffer_size()]
        .chunks(3)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    let colours: BTreeSet<[u8; 3]> = pixels.iter().copied().collect();
    let drawn = pixels.iter().filter(|p| **p != [255, 255, 255]).count();
    let share = drawn as f64 / pixels.len() as f64;
    assert!(
        colours.len() >= 20,
        "{}: {} colours",
        path.display(),
        colours.len()
    );
    assert!(
        (0.01..0.7).contains(&share),
        "{}: {:.1} % of pixels drawn",
        path.display(),
        100.0 * share
    );
}

/// The SVG has a fair number of shapes and every text in `labels`.
fn check_svg(path: &Path, labels: &[&str]) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(text.starts_with("<svg"), "{}", path.display());
    let shapes = [
        "<path",
        "<polyline",
        "<polygon",
        "<rect",
        "<circle",
        "<line",
    ]
    .iter()
    .map(|t| text.matches(t).count())
    .sum::<usize>();
    assert!(shapes >= 10, "{}: {shapes} shapes", path.display());
    for l in labels {
        assert!(text.contains(l), "{}: no `{l}`", path.display());
    }
    text
}

fn check_both(dir: &Path, name: &str, labels: &[&str]) -> String {
    check_png(&dir.join(format!("{name}.png")));
    check_svg(&dir.join(format!("{name}.svg")), labels)
}

const METRICS: [&str; 23] = [
    "success_pct",
    "delivered",
    "distance_km",
    "battery_pct",
    "battery_std_pct",
    "kwh_per_delivery",
    "min_soc_pct",
    "makespan_s",
    "lost_drones",
    "duplicate_visits",
    "decisions",
    "hallucination_pct",
    "override_pct",
    "executed_safety_violations",
    "episode_return",
    "episode_cost",
    "hallucination_duplicate_visit_pct",
    "hallucination_battery_unsafe_pct",
    "hallucination_inefficient_route_pct",
    "hallucination_sector_imbalance_pct",
    "hallucination_invalid_pct",
    "hallucination_capacity_pct",
    "hallucination_no_fly_pct",
];

/// A made-up but plausible value of a metric for a fleet size, policy index and seed.
fn value(metric: &str, size: f64, policy: usize, seed: u64) -> f64 {
    let k = metric.len() as f64;
    let wobble = (seed as f64 - 2.0) * 0.5;
    match metric {
        "success_pct" => {
            (60.0 + 40.0 * (size / 100.0).sqrt() - 5.0 * policy as f64 + wobble).min(100.0)
        }
        "battery_pct" => 80.0 - 6.0 * size.ln() + 3.0 * policy as f64 + wobble,
        "makespan_s" => 20000.0 / size + 100.0 * policy as f64 + 10.0 * wobble,
        _ => k + size / 10.0 + policy as f64 + 0.1 * wobble,
    }
}

/// Writes a sweep folder of the `safegpt-sweep/1` format: fleet sizes × `modes` × two
/// policies × three seeds. Returns the summary rows as (point, policy, metric, mean, ci).
fn write_sweep(
    dir: &Path,
    modes: &[&str],
) -> Vec<(String, String, String, String, f64, Option<f64>)> {
    let sizes = ["5", "10", "20", "50", "100"];
    let policies = ["gpt_only", "safegpt"];
    let seeds = [1u64, 2, 3];
    let with_mode = modes.len() > 1;
    let mut axes = vec![serde_json::json!({"path": "fleet.size", "values": sizes})];
    let mut point_axes = vec!["fleet.size"];
    if with_mode {
        axes.push(
            serde_json::json!({"path": "policy.hallucination.duplicate_visit", "values": modes}),
        );
        point_axes.push("policy.hallucination.duplicate_visit");
    }
    axes.push(serde_json::json!({"path": "policy", "values": policies}));
    axes.push(serde_json::json!({"path": "seed", "values": ["1", "2", "3"]}));
    let runs_total = sizes.len() * modes.len() * policies.len() * seeds.len();
    let manifest = serde_json::json!({
        "format": "safegpt-sweep/1",
        "scenario": "paper",
        "scenario_hash": "0123456789abcdef0123456789abcdef",
        "safegpt_version": "0.1.0",
        "git_revision": null,
        "axes": axes,
        "point_axes": point_axes,
        "policies": policies,
        "seeds": seeds,
        "runs_total": runs_total,
        "shard": null,
        "backend": "synthetic",
        "cassette": null,
    });
    std::fs::write(
        dir.join("manifest.json"),
        serde_json::to_string_pretty(&manifest).unwrap(),
    )
    .unwrap();
    let metrics: Vec<&str> = METRICS.to_vec();
    let axis_cols = point_axes.join(",");
    let mut runs = format!("run,{axis_cols},policy,seed,{}\n", metrics.join(","));
    let mut summary = format!("{axis_cols},policy,metric,n,mean,std,ci95\n");
    let mut rows = Vec::new();
    let mut run = 0;
    for size in sizes {
        for (mi, mode) in modes.iter().enumerate() {
            let point = if with_mode {
                format!("{size},{mode}")
            } else {
                size.to_string()
            };
            for (pi, policy) in policies.iter().enumerate() {
                let mut per_metric: Vec<Vec<f64>> = vec![Vec::new(); metrics.len()];
                for seed in seeds {
                    let vals: Vec<f64> = metrics
                        .iter()
                        .map(|m| value(m, size.parse().unwrap(), pi + mi, seed))
                        .collect();
                    runs.push_str(&format!(
                        "{run},{point},{policy},{seed},{}\n",
                        vals.iter()
                            .map(|v| v.to_string())
                            .collect::<Vec<_>>()
                            .join(",")
                    ));
                    run += 1;
                    for (k, v) in vals.into_iter().enumerate() {
                        per_metric[k].push(v);
                    }
                }
                for (k, m) in metrics.iter().enumerate() {
                    let xs = &per_metric[k];
                    let n = xs.len() as f64;
                    let mean = xs.iter().sum::<f64>() / n;
                    let std =
                        (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
                    let ci = 4.303 * std / n.sqrt();
                    summary.push_str(&format!("{point},{policy},{m},3,{mean},{std},{ci}\n"));
                    rows.push((
                        size.to_string(),
                        mode.to_string(),
                        policy.to_string(),
                        m.to_string(),
                        mean,
                        Some(ci),
                    ));
                }
            }
        }
    }
    std::fs::write(dir.join("runs.csv"), runs).unwrap();
    std::fs::write(dir.join("summary.csv"), summary).unwrap();
    rows
}

#[test]
fn sweep_figures_have_bands_legends_and_units_and_report_matches_the_summary() {
    let dir = temp_dir("sweep");
    let rows = write_sweep(&dir, &["0.1"]);
    let listed = ok(&safegpt(&["plot", s(&dir)]));
    let plots = dir.join("plots");
    for (name, label) in [
        ("success_pct", "delivery success [%]"),
        (
            "battery_pct",
            "energy used per drone [% of one battery capacity]",
        ),
        ("distance_km", "distance flown [km per episode]"),
        ("kwh_per_delivery", "energy per delivered package [kWh]"),
        ("hallucination_pct", "hallucinations [% of decisions]"),
        ("makespan_s", "makespan [s]"),
        ("override_pct", "overrides [% of decisions]"),
    ] {
        assert!(listed.contains(&format!("{name}.svg")), "{listed}");
        let svg = check_both(
            &plots,
            name,
            &[label, "fleet size [drones] (log scale)", "safegpt"],
        );
        // `gpt_only` has no shield: no overrides to draw, so it is left out of that figure.
        assert_eq!(
            svg.lines().any(|l| l.trim() == "gpt_only"),
            name != "override_pct",
            "{name}"
        );
        assert!(svg.contains("<polygon"), "{name}: the confidence band");
    }
    // Deterministic: a second run gives the same bytes.
    let again = dir.join("again");
    ok(&safegpt(&["plot", s(&dir), "--out", s(&again)]));
    for f in ["success_pct.svg", "success_pct.png"] {
        assert_eq!(
            std::fs::read(plots.join(f)).unwrap(),
            std::fs::read(again.join(f)).unwrap(),
            "{f}"
        );
    }
    // Chosen metrics only, and a wrong name names the ones there are.
    let only = dir.join("only");
    let listed = ok(&safegpt(&[
        "plot",
        s(&dir),
        "--out",
        s(&only),
        "--format",
        "svg",
        "--metrics",
        "min_soc_pct",
    ]));
    assert_eq!(listed.lines().count(), 1, "{listed}");
    check_svg(
        &only.join("min_soc_pct.svg"),
        &["lowest state of charge [%]"],
    );
    let bad = safegpt(&["plot", s(&dir), "--metrics", "nope"]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("kwh_per_delivery"));

    let md = ok(&safegpt(&["report", s(&dir)]));
    for title in [
        "**Delivery success**",
        "**Energy used per drone [% of one battery capacity; over 100 % after recharging]**",
        "**Hallucinations per constraint [% of decisions]**",
        "**Safety and efficiency**",
    ] {
        assert!(md.contains(title), "{title} in\n{md}");
    }
    assert!(
        md.contains("| fleet.size | policy | n | success [%] |"),
        "{md}"
    );
    for (size, _, policy, metric, mean, ci) in &rows {
        let cell = match metric.as_str() {
            "success_pct" => format!("{mean:.1} ± {:.1}", ci.unwrap()),
            "battery_pct" => format!("{mean:.1} ± {:.1}", ci.unwrap()),
            "hallucination_duplicate_visit_pct" => format!("{mean:.2}"),
            _ => continue,
        };
        let row_start = format!("| {size} | {policy} | 3 | {cell} |");
        assert!(md.contains(&row_start), "{row_start} in\n{md}");
    }
}

#[test]
fn a_second_point_axis_gives_one_figure_per_value() {
    let dir = temp_dir("sweep2");
    write_sweep(&dir, &["0.1", "0.3"]);
    let listed = ok(&safegpt(&[
        "plot",
        s(&dir),
        "--format",
        "png",
        "--metrics",
        "success_pct",
    ]));
    let plots = dir.join("plots");
    for v in ["0.1", "0.3"] {
        let name = format!("success_pct--policy.hallucination.duplicate_visit={v}.png");
        assert!(listed.contains(&name), "{listed}");
        check_png(&plots.join(name));
    }
    let md = ok(&safegpt(&["report", s(&dir)]));
    assert!(
        md.contains("| fleet.size | policy.hallucination.duplicate_visit | policy | n |"),
        "{md}"
    );
}

const SMALL: [&str; 4] = ["--set", "fleet.size=3", "--set", "horizon=60 steps of 10 s"];

#[test]
fn comparison_figures_and_the_report_equals_compare_markdown() {
    let dir = temp_dir("compare");
    let mut args = vec![
        "compare",
        "scenarios/paper.scn",
        "--seeds",
        "1,2",
        "--policies",
        "greedy,gpt_only,gpt_rules",
        "--out",
        s(&dir),
    ];
    args.extend(SMALL);
    ok(&safegpt(&args));
    ok(&safegpt(&["plot", s(&dir)]));
    let plots = dir.join("plots");
    check_both(
        &plots,
        "battery_per_drone",
        &[
            "energy used [% of one battery capacity]",
            "drone",
            "greedy",
            "gpt_only",
            "gpt_rules",
        ],
    );
    for (name, label) in [
        ("success_pct", "delivery success [%]"),
        ("distance_km", "distance flown [km per episode]"),
        (
            "battery_pct",
            "energy used per drone [% of one battery capacity]",
        ),
        ("kwh_per_delivery", "energy per delivered package [kWh]"),
    ] {
        check_both(&plots, name, &[label, "policy"]);
    }
    check_both(
        &plots,
        "hallucinations",
        &["hallucinations [% of decisions]", "gpt_only", "gpt_rules"],
    );
    // The paper's central claim, from the engine's ledger of what was flown.
    check_both(
        &plots,
        "executed_violations",
        &[
            "executed violations [per episode]",
            "duplicate",
            "no-fly",
            "gpt_only",
        ],
    );
    // For print: twice the size, no title.
    let print = dir.join("print");
    ok(&safegpt(&[
        "plot",
        s(&dir),
        "--out",
        s(&print),
        "--scale",
        "2",
        "--no-title",
    ]));
    let png = std::fs::read(print.join("success_pct.png")).unwrap();
    let header = png::Decoder::new(std::io::Cursor::new(png))
        .read_info()
        .unwrap()
        .info()
        .clone();
    assert_eq!((header.width, header.height), (1920, 1200));
    let svg = std::fs::read_to_string(print.join("success_pct.svg")).unwrap();
    assert!(!svg.contains("Delivery success ("), "the title is left out");
    assert!(
        std::fs::read_to_string(plots.join("success_pct.svg"))
            .unwrap()
            .contains("Delivery success ("),
        "and drawn by default"
    );
    let md = ok(&safegpt(&["report", s(&dir)]));
    assert_eq!(
        md,
        std::fs::read_to_string(dir.join("comparison.md")).unwrap()
    );
}

#[test]
fn training_figures_and_the_report_matches_the_log() {
    let dir = temp_dir("train");
    let (ckpt, log) = (dir.join("ck.json"), dir.join("log.jsonl"));
    let mut args = vec![
        "train",
        "scenarios/paper.scn",
        "--episodes",
        "48",
        "--quiet",
        "--out",
        s(&ckpt),
        "--log",
        s(&log),
    ];
    args.extend(SMALL);
    ok(&safegpt(&args));
    let listed = ok(&safegpt(&["plot", s(&dir)]));
    let plots = dir.join("plots");
    for (name, label) in [
        ("reward", "mean episode return"),
        ("distance", "distance flown per episode [km]"),
        (
            "battery",
            "energy used per drone [% of one battery capacity]",
        ),
        ("success", "delivery success [%]"),
        ("overrides", "overrides [% of decisions]"),
        ("lambda", "multiplier λ"),
        ("cost", "mean episode cost"),
    ] {
        assert!(listed.contains(&format!("{name}.png")), "{listed}");
        check_both(&plots, name, &[label, "training episodes"]);
    }
    let log_text = std::fs::read_to_string(&log).unwrap();
    let lines: Vec<serde_json::Value> = log_text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 6, "48 episodes in iterations of 8");
    let md = ok(&safegpt(&["report", s(&dir)]));
    assert!(
        md.contains("**Training run `log`**: 6 iterations, 48 episodes (8 per iteration)"),
        "{md}"
    );
    // Windows of one iteration: the first and the last line.
    let first = lines[0]["mean_return"].as_f64().unwrap();
    let last = lines[5]["mean_return"].as_f64().unwrap();
    let row = format!(
        "| mean episode return | {first:.2} | {last:.2} | {:+.2} |",
        last - first
    );
    assert!(md.contains(&row), "{row} in\n{md}");
    let km = lines[5]["distance_m"].as_f64().unwrap() / 1000.0;
    assert!(md.contains(&format!(" {km:.2} |")), "{md}");
    // A log file by itself works too.
    let md_file = ok(&safegpt(&["report", s(&log)]));
    assert_eq!(md, md_file);
}

#[test]
fn a_folder_without_results_is_a_clear_error() {
    let dir = temp_dir("empty");
    std::fs::write(dir.join("notes.txt"), "nothing").unwrap();
    for cmd in ["plot", "report"] {
        let out = safegpt(&[cmd, s(&dir)]);
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("holds no results"), "{err}");
    }
}

/// From writing the sweep to the figures: a real `safegpt sweep` (three fleet sizes, two
/// seeds, greedy and a noisy SafeGPT), then `plot` and `report` on its folder. The figures
/// carry both policies and the fleet-size axis; the report's success table holds the means
/// of `summary.csv`.
#[test]
fn a_real_sweep_goes_straight_to_figures_and_tables() {
    let dir = temp_dir("real-sweep");
    ok(&safegpt(&[
        "sweep",
        "scenarios/fleet_sweep.scn",
        "--sweep",
        "fleet.size=2,4,8",
        "--seeds",
        "1..2",
        "--policies",
        "greedy,safegpt",
        "--set",
        "customers.generate.count=20",
        "--set",
        "horizon=40 steps of 10 s",
        "--set",
        "policy.hallucination.duplicate_visit=0.3",
        "--quiet",
        "--out",
        s(&dir),
    ]));
    let listed = ok(&safegpt(&["plot", s(&dir)]));
    let plots = dir.join("plots");
    for (name, label, greedy_drawn) in [
        ("success_pct", "delivery success [%]", true),
        (
            "battery_pct",
            "energy used per drone [% of one battery capacity]",
            true,
        ),
        // `greedy` asks no GPT: it has no hallucinations and is left out, not drawn at 0.
        (
            "hallucination_pct",
            "hallucinations [% of decisions]",
            false,
        ),
    ] {
        assert!(listed.contains(&format!("{name}.png")), "{listed}");
        let svg = check_both(&plots, name, &[label, "fleet size [drones]", "safegpt"]);
        assert_eq!(
            svg.lines().any(|l| l.trim() == "greedy"),
            greedy_drawn,
            "{name}: greedy in the legend"
        );
        assert!(!svg.contains("log scale"), "2 to 8 drones is a linear axis");
    }
    let md = ok(&safegpt(&["report", s(&dir)]));
    let summary = std::fs::read_to_string(dir.join("summary.csv")).unwrap();
    let mut checked = 0;
    for line in summary.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        if f[2] != "success_pct" {
            continue;
        }
        let mean: f64 = f[4].parse().unwrap();
        let row = format!("| {} | {} | {} | {mean:.1} ± ", f[0], f[1], f[3]);
        assert!(md.contains(&row), "no `{row}` in\n{md}");
        checked += 1;
    }
    assert_eq!(checked, 6, "3 fleet sizes x 2 policies");
    // The noisy GPT hallucinates and the shield overrides: the hallucination column is not
    // all zero for safegpt.
    let table: Vec<&str> = md
        .lines()
        .skip_while(|l| !l.starts_with("**Hallucinations per constraint"))
        .skip(4)
        .take_while(|l| l.starts_with('|'))
        .collect();
    assert_eq!(table.len(), 6, "{md}");
    let nonzero = |l: &&str| {
        l.split('|')
            .skip(4)
            .filter_map(|v| v.trim().parse::<f64>().ok())
            .any(|v| v > 0.0)
    };
    assert!(
        table
            .iter()
            .filter(|l| l.contains("| safegpt |"))
            .any(nonzero),
        "{md}"
    );
    assert!(
        !table
            .iter()
            .filter(|l| l.contains("| greedy |"))
            .any(nonzero),
        "greedy has no GPT: {md}"
    );
}

/// An interrupted sweep (no `summary.csv`, some runs on disk) is reported as partial, with
/// the finished runs' tables, instead of "holds no results".
#[test]
fn report_on_an_interrupted_sweep_says_partial_and_shows_the_finished_runs() {
    let dir = temp_dir("partial_sweep");
    ok(&safegpt(&[
        "sweep",
        "scenarios/fleet_sweep.scn",
        "--seeds",
        "1..3",
        "--policies",
        "greedy",
        "--sweep",
        "fleet.size=2",
        "--set",
        "customers.generate.count=5",
        "--set",
        "horizon=10 steps of 10 s",
        "--quiet",
        "--out",
        s(&dir),
    ]));
    std::fs::remove_file(dir.join("summary.csv")).unwrap();
    let runs: Vec<_> = std::fs::read_dir(dir.join("runs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert!(runs.len() >= 3, "{runs:?}");
    let mut runs = runs;
    runs.sort();
    std::fs::remove_file(&runs[0]).unwrap();
    let out = safegpt(&["report", s(&dir)]);
    let text = ok(&out);
    assert!(text.contains("**partial: 2 of 3 runs**"), "{text}");
    assert!(text.contains("| 2 | greedy | 2 |"), "{text}");
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("--resume"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
