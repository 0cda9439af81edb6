//! The server driven over the protocol in memory: diagnostics as the text changes (in the
//! document, in an import, of policy parameters), hover, completion, definition, formatting
//! and shutdown.

use crate::client::{Client, pos, uri};
use serde_json::Value;

/// An imported world with a sector and the main file that uses it. `{POWER}` and `{NAME}`
/// are replaced by the tests. The name holds characters outside the BMP so that a column
/// counted in bytes or in characters would be wrong.
const COMMON: &str = "world {\n    bounds = square(1000 m)\n    sector west_half = polygon((-501 m, -501 m), (0.01 m, -501 m), (0.01 m, 501 m), (-501 m, 501 m))\n    sector east_half = polygon((0 m, -501 m), (501 m, -501 m), (501 m, 501 m), (0 m, 501 m))\n}\n";
const MAIN: &str = "import \"common.scn\"\nname = \"Zürich 𝄞\"; seed = 3\naircraft quad {\n    preset = small_quadrotor\n}\nfleet {\n    size = 2\n    aircraft = quad\n}\nchargers {\n    count = 1\n    power = {POWER}\n}\ncustomers {\n    generate {\n        count = 10\n        placement = uniform(west_half)\n    }\n}\nhorizon = 300 steps of 10 s\npolicy {\n    name = {NAME}\n}\n";

fn main_text(power: &str, name: &str) -> String {
    MAIN.replace("{POWER}", power).replace("{NAME}", name)
}

fn codes(diags: &[Value]) -> Vec<&str> {
    diags.iter().filter_map(|d| d["code"].as_str()).collect()
}

struct Files {
    main: String,
    common: String,
    main_path: std::path::PathBuf,
    common_path: std::path::PathBuf,
}

fn files(common: &str) -> Files {
    let dir = safegpt_test_support::temp_dir("lsp-protocol");
    let common_path = dir.join("common.scn");
    let main_path = dir.join("main.scn");
    std::fs::write(&common_path, common).unwrap();
    std::fs::write(&main_path, main_text("500 W", "greedy")).unwrap();
    Files {
        main: uri(&main_path),
        common: uri(&common_path),
        main_path,
        common_path,
    }
}

#[test]
fn diagnostics_follow_the_unsaved_text_with_check_s_codes_and_utf16_ranges() {
    let f = files(COMMON);
    let mut c = Client::start();
    // A bare number where a power is expected: `safegpt check`'s `scn::unit::missing`.
    let bad = main_text("500", "greedy");
    c.open(&f.main, &bad);
    let d = c.diagnostics(&f.main);
    assert_eq!(codes(&d), ["scn::unit::missing"], "{d:?}");
    let (line, col) = pos(&bad, "power = 500", "power = ".len());
    assert_eq!(d[0]["range"]["start"]["line"], line);
    assert_eq!(d[0]["range"]["start"]["character"], col);
    assert_eq!(d[0]["range"]["end"]["character"], col + 3);
    assert_eq!(d[0]["severity"], 1);
    let message = d[0]["message"].as_str().unwrap();
    assert!(message.contains("add a unit"), "{message}");
    // The same problem as the checker reports it, from the same text.
    let checked =
        safegpt_lab::load::load_scenario_text(&f.main_path, &bad, &Default::default()).unwrap_err();
    assert!(message.starts_with(&checked.problems()[0].message));

    // A column past a non-BMP character on the same line: UTF-16 units, not bytes or chars.
    let seed_bad = bad
        .replace("seed = 3", "seed = -3")
        .replace("power = 500", "power = 500 W");
    c.change(&f.main, 2, &seed_bad);
    let d = c.diagnostics(&f.main);
    assert_eq!(d.len(), 1, "{d:?}");
    let (line, col) = pos(&seed_bad, "seed = -3", "seed = ".len());
    assert_eq!(
        (
            d[0]["range"]["start"]["line"].clone(),
            d[0]["range"]["start"]["character"].clone()
        ),
        (line.into(), col.into())
    );
    assert_eq!(
        col as usize,
        "name = \"Zürich 𝄞\"; seed = ".encode_utf16().count()
    );

    // The fix clears them: an empty list is published.
    c.change(&f.main, 3, &main_text("500 W", "greedy"));
    assert_eq!(c.diagnostics(&f.main), Vec::<Value>::new());

    // A policy parameter the chosen policy does not take: the registry's check, at the key.
    let param = main_text("500 W", "gpt_only\n    temperatur = 0.2");
    c.change(&f.main, 4, &param);
    let d = c.diagnostics(&f.main);
    assert_eq!(codes(&d), ["scn::policy::unknown_param"], "{d:?}");
    let (line, col) = pos(&param, "temperatur", 0);
    assert_eq!(d[0]["range"]["start"]["line"], line);
    assert_eq!(d[0]["range"]["start"]["character"], col);
    assert!(
        d[0]["message"].as_str().unwrap().contains("temperature"),
        "{d:?}"
    );
    c.shutdown();
}

#[test]
fn problems_in_an_import_are_shown_there_and_on_the_import_and_unsaved_imports_count() {
    let f = files(&COMMON.replace("square(1000 m)", "square(1000)"));
    let mut c = Client::start();
    let good = main_text("500 W", "greedy");
    c.open(&f.main, &good);
    // Published for the imported file (at its own position) and for the main file (on the
    // import statement); the order of the two notifications is by URI.
    let common = c.diagnostics(&f.common);
    assert_eq!(codes(&common), ["scn::unit::missing"], "{common:?}");
    assert_eq!(common[0]["range"]["start"]["line"], 1);
    // In the main file: the import's problem on the import statement (and what follows from
    // it: the sector the broken world would define is unknown).
    let main = c.diagnostics(&f.main);
    assert_eq!(
        codes(&main),
        ["scn::name::unknown", "scn::unit::missing"],
        "{main:?}"
    );
    let on_import = &main[1];
    let (line, col) = pos(&good, "\"common.scn\"", 0);
    assert_eq!(on_import["range"]["start"]["line"], line);
    assert_eq!(on_import["range"]["start"]["character"], col);
    assert_eq!(on_import["range"]["end"]["character"], col + 12);
    assert!(
        on_import["message"]
            .as_str()
            .unwrap()
            .contains("common.scn")
    );

    // Opening the import with fixed, unsaved text: the load reads the buffer, not the disk.
    c.open(&f.common, COMMON);
    // The common file is a fragment, so on its own it lacks a fleet (what `safegpt check
    // common.scn` says too); its unit problem is gone.
    let common = c.diagnostics(&f.common);
    assert!(
        !codes(&common).contains(&"scn::unit::missing"),
        "{common:?}"
    );
    assert!(codes(&common).contains(&"scn::missing"), "{common:?}");
    assert_eq!(c.diagnostics(&f.main), Vec::<Value>::new());
    c.shutdown();
}

#[test]
fn hover_completion_definition_and_formatting() {
    let f = files(COMMON);
    let mut c = Client::start();
    let text = main_text("500 W", "greedy");
    c.open(&f.main, &text);
    assert_eq!(c.diagnostics(&f.main), Vec::<Value>::new());

    // Hover: a key's meaning, unit and range from the checker's table.
    let (l, ch) = pos(&text, "power", 1);
    let h = c.at("textDocument/hover", &f.main, l, ch);
    let value = h["contents"]["value"].as_str().unwrap();
    let entry = safegpt_dsl::schema::CHARGERS.any("power").unwrap();
    assert!(value.contains(entry.meaning), "{value}");
    assert!(value.contains("`kW`") && value.contains("> 0"), "{value}");
    // A unit.
    let (l, ch) = pos(&text, "500 W", 4);
    let h = c.at("textDocument/hover", &f.main, l, ch);
    assert!(
        h["contents"]["value"].as_str().unwrap().contains("power"),
        "{h}"
    );
    // A policy name: the registry's summary.
    let (l, ch) = pos(&text, "greedy", 2);
    let h = c.at("textDocument/hover", &f.main, l, ch);
    let greedy = safegpt_policies::registry::descriptor("greedy").unwrap();
    assert!(
        h["contents"]["value"]
            .as_str()
            .unwrap()
            .contains(greedy.summary),
        "{h}"
    );
    // A block name.
    let (l, ch) = pos(&text, "customers {", 0);
    let h = c.at("textDocument/hover", &f.main, l, ch);
    assert!(
        h["contents"]["value"]
            .as_str()
            .unwrap()
            .contains(safegpt_dsl::schema::CUSTOMERS.meaning),
        "{h}"
    );
    // A label defined in the import.
    let (l, ch) = pos(&text, "west_half", 1);
    let h = c.at("textDocument/hover", &f.main, l, ch);
    assert!(
        h["contents"]["value"]
            .as_str()
            .unwrap()
            .contains("common.scn"),
        "{h}"
    );
    // Nothing on a number.
    let (l, ch) = pos(&text, "count = 10", 9);
    assert_eq!(c.at("textDocument/hover", &f.main, l, ch), Value::Null);

    // Completion: the enclosing block's keys, context-aware.
    let typing = text.replace(
        "    preset = small_quadrotor\n",
        "    preset = small_quadrotor\n    battery {\n        re\n    }\n",
    );
    c.change(&f.main, 2, &typing);
    let _ = c.diagnostics(&f.main);
    let (l, ch) = pos(&typing, "        re\n", 10);
    let labels = completion_labels(c.at("textDocument/completion", &f.main, l, ch));
    assert_eq!(labels, ["reserve"]);
    let (l, _) = pos(&typing, "        re\n", 0);
    let labels = completion_labels(c.at("textDocument/completion", &f.main, l, 8));
    assert_eq!(labels, ["capacity", "initial", "reserve", "charge_cap"]);
    // Values: aircraft labels and presets; policy names; units of the key's dimension;
    // sector labels from the import.
    let (l, ch) = pos(&typing, "aircraft = quad", "aircraft = ".len());
    let labels = completion_labels(c.at("textDocument/completion", &f.main, l, ch));
    assert_eq!(
        labels,
        ["quad", "paper_table", "derived", "small_quadrotor"]
    );
    let (l, ch) = pos(&typing, "name = greedy", "name = ".len());
    let labels = completion_labels(c.at("textDocument/completion", &f.main, l, ch));
    assert_eq!(labels, safegpt_policies::registry::NAMES);
    let (l, ch) = pos(&typing, "500 W", 4);
    let labels = completion_labels(c.at("textDocument/completion", &f.main, l, ch));
    assert_eq!(labels, ["W", "kW", "MW"]);
    let (l, ch) = pos(&typing, "uniform(west_half)", "uniform(".len());
    let labels = completion_labels(c.at("textDocument/completion", &f.main, l, ch));
    assert!(
        labels.contains(&"west_half".to_string()) && labels.contains(&"east_half".to_string()),
        "{labels:?}"
    );
    // A built-in check after `require`.
    let labels = completion_labels(c.at("textDocument/completion", &f.main, 0, 0));
    assert!(!labels.contains(&"reachable".to_string()));
    // Top level: blocks, keys and keywords.
    let labels = completion_labels(c.at("textDocument/completion", &f.main, 0, 0));
    for want in ["world", "horizon", "import", "sweep"] {
        assert!(labels.contains(&want.to_string()), "{want} in {labels:?}");
    }

    // Definition: a label (same file), a label in the import, the import itself.
    let (l, ch) = pos(&typing, "aircraft = quad", "aircraft = q".len());
    let d = c.at("textDocument/definition", &f.main, l, ch);
    assert_eq!(d["uri"], f.main.as_str());
    let (dl, dc) = pos(&typing, "aircraft quad", "aircraft ".len());
    assert_eq!(
        (
            d["range"]["start"]["line"].clone(),
            d["range"]["start"]["character"].clone()
        ),
        (dl.into(), dc.into())
    );
    let (l, ch) = pos(&typing, "uniform(west_half)", "uniform(w".len());
    let d = c.at("textDocument/definition", &f.main, l, ch);
    assert_eq!(d["uri"], f.common.as_str());
    assert_eq!(d["range"]["start"]["line"], 2);
    let (l, ch) = pos(&typing, "common.scn", 2);
    let d = c.at("textDocument/definition", &f.main, l, ch);
    let got = lsp_types::Url::parse(d["uri"].as_str().unwrap())
        .unwrap()
        .to_file_path()
        .unwrap();
    assert_eq!(
        std::fs::canonicalize(got).unwrap(),
        std::fs::canonicalize(&f.common_path).unwrap()
    );

    // Inside `policy { }`: `name` and every registered policy's parameters; inside one of
    // its blocks, that block's keys.
    let (l, ch) = pos(&typing, "    name = greedy", 4);
    let labels = completion_labels(c.at("textDocument/completion", &f.main, l, ch));
    for want in [
        "name",
        "temperature",
        "hallucination",
        "checkpoint",
        "dispatch",
    ] {
        assert!(labels.contains(&want.to_string()), "{want} in {labels:?}");
    }
    let in_block = typing.replace(
        "    name = greedy\n",
        "    name = gpt_only\n    hallucination {\n        \n    }\n",
    );
    c.change(&f.main, 3, &in_block);
    let _ = c.diagnostics(&f.main);
    let (l, ch) = pos(
        &in_block,
        "hallucination {\n        ",
        "hallucination {\n        ".len(),
    );
    let labels = completion_labels(c.at("textDocument/completion", &f.main, l, ch));
    assert!(
        labels.contains(&"battery_unsafe".to_string())
            && !labels.contains(&"temperature".to_string()),
        "{labels:?}"
    );

    // Built-in checks after `require`, in the checker's order.
    let req = format!("{typing}require rea\n");
    c.change(&f.main, 3, &req);
    let _ = c.diagnostics(&f.main);
    let (l, ch) = pos(&req, "require rea", "require rea".len());
    let labels = completion_labels(c.at("textDocument/completion", &f.main, l, ch));
    assert_eq!(labels, ["customers_reachable", "reachable"]);

    // Formatting: `safegpt fmt`'s text as one edit; nothing when formatted; null when the
    // text does not parse.
    let messy = "seed=3;horizon = 300 steps of 10 s\n";
    c.change(&f.main, 3, messy);
    let _ = c.diagnostics(&f.main);
    let params = serde_json::json!({ "textDocument": { "uri": f.main }, "options": { "tabSize": 4, "insertSpaces": true } });
    let edits = c.request("textDocument/formatting", params.clone());
    assert_eq!(edits.as_array().map(Vec::len), Some(1), "{edits}");
    assert_eq!(
        edits[0]["newText"],
        safegpt_dsl::format_source(messy).unwrap().as_str()
    );
    assert_eq!(edits[0]["range"]["end"]["line"], 1);
    c.change(&f.main, 4, "seed = 3\n");
    let _ = c.diagnostics(&f.main);
    assert_eq!(
        c.request("textDocument/formatting", params.clone()),
        serde_json::json!([])
    );
    c.change(&f.main, 5, "world { bounds = \n");
    let _ = c.diagnostics(&f.main);
    assert_eq!(c.request("textDocument/formatting", params), Value::Null);
    c.shutdown();
}

fn completion_labels(v: Value) -> Vec<String> {
    v.as_array()
        .unwrap_or_else(|| panic!("not a list: {v}"))
        .iter()
        .map(|i| i["label"].as_str().unwrap().to_string())
        .collect()
}

#[test]
fn odd_input_never_ends_the_server() {
    let mut c = Client::start();
    let uri = "file:///nonexistent/odd.scn";
    for (v, text) in [
        "",
        "\u{feff}",
        "world {",
        "}}}",
        "é𝄞 = \"",
        "import \"\"",
        "x = 1 \u{1d11e}\r\n",
    ]
    .iter()
    .enumerate()
    {
        c.change(uri, v as i32, text);
        if v == 0 {
            c.open(uri, text);
        }
        for line in 0..3 {
            for ch in [0, 1, 2, 5, 100] {
                for m in [
                    "textDocument/hover",
                    "textDocument/completion",
                    "textDocument/definition",
                ] {
                    let _ = c.at(m, uri, line, ch);
                }
            }
        }
    }
    // An unknown document and an unknown method are answered, not fatal.
    assert_eq!(
        c.at("textDocument/hover", "file:///nowhere.scn", 0, 0),
        Value::Null
    );
    c.shutdown();
}
