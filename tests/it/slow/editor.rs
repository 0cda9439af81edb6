//! `safegpt lsp` in a real editor: Debian's Neovim, headless, starts it through its built-in
//! LSP client (`editor/nvim.lua`), opens a scenario with an error, waits for the diagnostic,
//! asks for a hover, fixes the line and waits for the diagnostic to clear (skipped, with a
//! message, where nvim is not installed).

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn nvim() -> Option<PathBuf> {
    ["/usr/bin/nvim", "/usr/local/bin/nvim"]
        .iter()
        .map(PathBuf::from)
        .find(|p| p.exists())
}

const SCENARIO: &str = "world {\n    bounds = square(1000 m)\n}\nfleet {\n    size = 2\n    aircraft = small_quadrotor\n}\nchargers {\n    power = 500\n}\ncustomers {\n    generate {\n        count = 10\n    }\n}\nhorizon = 300 steps of 10 s\n";

#[test]
fn neovim_shows_the_diagnostic_and_the_hover_and_clears_it_after_a_fix() {
    let Some(nvim) = nvim() else {
        eprintln!("skipped: nvim not installed (apt-get install neovim)");
        return;
    };
    let dir = safegpt_test_support::temp_dir("editor-nvim");
    let file = dir.join("broken.scn");
    std::fs::write(&file, SCENARIO).unwrap();
    let result = dir.join("result.json");
    let script = crate::common::root().join("tests/it/slow/editor/nvim.lua");
    let mut child = Command::new(nvim)
        .args(["--headless", "-u", "NONE", "-i", "NONE", "-n", "-c"])
        .arg(format!("luafile {}", script.display()))
        .env("SAFEGPT_BIN", env!("CARGO_BIN_EXE_safegpt"))
        .env("SCN_FILE", &file)
        .env("RESULT_FILE", &result)
        // `power` on line 8 (0-based), column 5.
        .env("HOVER_LINE", "8")
        .env("HOVER_CHAR", "5")
        .env("FIX_LINE", "8")
        .env("FIX_TEXT", "    power = 500 W")
        .env("XDG_STATE_HOME", &dir)
        .env("XDG_DATA_HOME", &dir)
        .env("XDG_CONFIG_HOME", &dir)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("nvim starts");
    let deadline = Instant::now() + Duration::from_secs(180);
    loop {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("nvim did not finish in 180 s");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let text = std::fs::read_to_string(&result)
        .unwrap_or_else(|e| panic!("nvim wrote no result ({e}); stderr: {:?}", child.stderr));
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert!(v.get("error").is_none(), "{v}");
    assert_eq!(v["published"], true, "{v}");
    let d = &v["diagnostics"];
    assert_eq!(d.as_array().map(Vec::len), Some(1), "{v}");
    assert_eq!(d[0]["code"], "scn::unit::missing", "{v}");
    assert_eq!(
        (d[0]["lnum"].clone(), d[0]["col"].clone()),
        (8.into(), 12.into()),
        "{v}"
    );
    assert!(
        d[0]["message"].as_str().unwrap().contains("add a unit"),
        "{v}"
    );
    let hover = v["hover"]
        .as_str()
        .unwrap_or_else(|| panic!("no hover: {v}"));
    assert!(
        hover.contains(safegpt_dsl::schema::CHARGERS.any("power").unwrap().meaning),
        "{hover}"
    );
    assert!(hover.contains("`kW`"), "{hover}");
    assert_eq!(v["cleared"], true, "{v}");
}
