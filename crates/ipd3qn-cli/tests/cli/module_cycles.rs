//! scripts/module-cycles, the CI check that the library's modules import no circle, on
//! module graphs written as cargo-modules writes them: it must fail on a circle, name it,
//! and pass a layered graph (the real library's graph is checked by .ci/run).

use std::process::Output;

use crate::common::*;

/// A graph in cargo-modules' DOT: `mods` as module nodes, `uses` as item-level edges.
fn dot(mods: &[&str], uses: &[(&str, &str)]) -> String {
    let mut s = String::from("digraph {\n");
    s.push_str("    \"ipd3qn\" [label=\"crate|ipd3qn\"]; // \"crate\" node\n");
    for m in mods {
        s.push_str(&format!(
            "    \"ipd3qn::{m}\" [label=\"pub mod|{m}\"]; // \"mod\" node\n"
        ));
    }
    for (a, b) in uses {
        s.push_str(&format!(
            "    \"ipd3qn::{a}\" -> \"ipd3qn::{b}\" [label=\"uses\", color=\"#7f7f7f\", style=\"dashed\"] [constraint=false]; // \"uses\" edge\n"
        ));
    }
    s.push_str("}\n");
    s
}

fn check(name: &str, graph: &str) -> Output {
    let dir = temp_dir(name);
    let file = dir.join("modules.dot");
    std::fs::write(&file, graph).unwrap();
    let o = std::process::Command::new(root().join("scripts/module-cycles"))
        .arg("--dot")
        .arg(&file)
        .current_dir(root())
        .output()
        .unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    o
}

#[test]
fn module_cycles_fails_on_a_circle_and_names_it() {
    // The env naming a planner that names the env: the circle issue #39 removed.
    let mods = ["env", "env::usv", "planners", "planners::shield", "report"];
    let graph = dot(
        &mods,
        &[
            ("env::usv::Usv", "planners::shield::Shield"),
            ("planners::shield::Shield", "env::usv::Usv"),
            ("report::draw", "env::usv::Usv"),
        ],
    );
    let o = check("cycles-circle", &graph);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("import circle: ipd3qn::env::usv -> ipd3qn::planners::shield -> ipd3qn::env::usv"),
        "{err}"
    );
    assert!(err.contains("ipd3qn::env::usv uses ipd3qn::planners::shield"), "{err}");
    assert!(!err.contains("ipd3qn::report"), "report is outside the circle: {err}");
}

#[test]
fn module_cycles_passes_layers_and_a_module_tree_split_over_files() {
    // A long path one way, and a parent with its child naming each other (one module
    // tree over files, as `usv` and `usv::step`): no circle.
    let mods = ["env", "env::usv", "env::usv::step", "planners", "report"];
    let graph = dot(
        &mods,
        &[
            ("report::draw", "planners::plan"),
            ("planners::plan", "env::usv::Usv"),
            ("env::usv::Usv", "env::usv::step::SIMPSON"),
            ("env::usv::step::SIMPSON", "env::usv::Usv"),
        ],
    );
    let o = check("cycles-layers", &graph);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("no import circle among 6 modules"));
}
