//! `softreach converge`: its JSON against `softreach solve` on the same meshes, its exit codes
//! and its refusals.

use std::process::{Command, Output};

fn softreach(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_softreach"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap()
}

fn json(o: &Output) -> serde_json::Value {
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| {
        panic!(
            "{e}: {}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        )
    })
}

fn displacement(v: &serde_json::Value) -> [f64; 3] {
    let a = v.as_array().unwrap();
    [0, 1, 2].map(|i| a[i].as_f64().unwrap())
}

/// Two levels of the small trunk: level 0 is `solve` on the scenario, level 1 `solve` on it
/// with `[mesh] refine = 1`; the change (about 9 % at 100 N) shows the mesh not converged
/// (exit 1).
#[test]
fn converge_reports_the_levels_solve_gives_and_a_lower_bound() {
    let o = softreach(&[
        "converge",
        "scenarios/trunk-small.toml",
        "--levels",
        "2",
        "--u",
        "100,0,0",
        "--u",
        "0,30,30",
        "--json",
    ]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let js = json(&o);
    assert_eq!(js["levels"].as_array().unwrap().len(), 2);
    assert_eq!(js["levels"][1]["refine"], 1);
    assert_eq!(js["actuators"][0]["unit"], "N");
    assert_eq!(js["verdict"]["kind"], "outside");
    assert_eq!(js["verdict"]["input"], 1);
    let level0 = json(&softreach(&[
        "solve",
        "scenarios/trunk-small.toml",
        "--u",
        "100,0,0",
        "--json",
    ]));
    let refined =
        std::env::temp_dir().join(format!("softreach-converge-{}.toml", std::process::id()));
    let text = std::fs::read_to_string("scenarios/trunk-small.toml")
        .unwrap()
        .replace("[mesh]\n", "[mesh]\nrefine = 1\n");
    std::fs::write(&refined, text).unwrap();
    let level1 = json(&softreach(&[
        "solve",
        refined.to_str().unwrap(),
        "--u",
        "100,0,0",
        "--json",
    ]));
    let _ = std::fs::remove_file(&refined);
    assert_eq!(js["levels"][1]["free_dofs"], level1["free_dofs"]);
    let d0 = displacement(&js["inputs"][0]["solves"][0]["displacement"]);
    let d1 = displacement(&js["inputs"][0]["solves"][1]["displacement"]);
    let s0 = displacement(&level0["displacement"]);
    let s1 = displacement(&level1["displacement"]);
    for i in 0..3 {
        assert!((d0[i] - s0[i]).abs() < 1e-9, "{d0:?} {s0:?}");
        assert!((d1[i] - s1[i]).abs() < 1e-9, "{d1:?} {s1:?}");
    }
    let est = &js["inputs"][0]["estimate"];
    assert_eq!(est["kind"], "lower_bound");
    let norm = |d: [f64; 3]| d.iter().map(|x| x * x).sum::<f64>().sqrt();
    let change = norm([d1[0] - d0[0], d1[1] - d0[1], d1[2] - d0[2]]) / norm(d1);
    assert!((est["change"].as_f64().unwrap() - change).abs() < 1e-12);
    assert!(change > 0.05, "{change}");
}

#[test]
fn converge_text_names_the_verdict() {
    let o = softreach(&[
        "converge",
        "scenarios/trunk-small.toml",
        "--levels",
        "2",
        "--u",
        "30,0,0",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("input 1: t1 30 N, t2 0 N, t3 0 N"), "{text}");
    assert!(text.contains("change from level 0 to 1"), "{text}");
    assert!(text.contains("verdict: NOT converged"), "{text}");
    let progress = String::from_utf8_lossy(&o.stderr);
    assert!(
        progress.contains("converge: level 1, input 1: solved"),
        "{progress}"
    );
}

#[test]
fn converge_refuses_bad_options_with_exit_2() {
    for (args, says) in [
        (
            &["--u", "1,2"][..],
            "input 1 has 2 values but the scenario has 3 actuators",
        ),
        (&["--u", "500,0,0"][..], "outside its bounds [0, 100] N"),
        (&["--u", "1,x,0"][..], "`x` in `1,x,0` is not a number"),
        (&["--levels", "1"][..], "at least 2 levels"),
        (
            &["--levels", "5"][..],
            "more than the 3 levels `[mesh] refine` allows",
        ),
        (&["--tol", "0"][..], "--tol 0"),
    ] {
        let mut all = vec!["converge", "scenarios/trunk-small.toml"];
        all.extend_from_slice(args);
        let o = softreach(&all);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(o.stdout.is_empty(), "{args:?}");
    }
}
