//! Scenario files: the shipped paper scenario is the paper's setup, and
//! field paths point at lines.

use std::path::Path;

use sim_runner::{FieldPath, Scenario};

#[test]
fn paper_ron_is_the_paper_setup() {
    let path = crate::root().join("scenarios/paper.ron");
    let from_file = Scenario::load(&path).unwrap();
    assert_eq!(from_file, Scenario::paper());
}

#[test]
fn scenarios_round_trip_through_ron() {
    let s = Scenario::paper();
    let text = s.to_ron();
    let back = Scenario::from_ron(&text, Path::new("roundtrip.ron")).unwrap();
    assert_eq!(back, s);
}

#[test]
fn field_paths_locate_lines() {
    let text = "(\n  name: \"x\",\n  controllers: [\n    (label: \"a\", law: Ntsmc(kappa: 1.0)),\n    (label: \"b\",\n     law: TsNtsmc(\n       t_s: 0.0)),\n  ],\n)";
    let p = FieldPath::root()
        .key("controllers")
        .index(1)
        .key("law")
        .key("t_s");
    assert_eq!(p.to_string(), "controllers[1].law.t_s");
    assert_eq!(p.locate(text), Some((7, 8)));
    let k = FieldPath::root().key("controllers[0].law.kappa");
    assert_eq!(k.locate(text), Some((4, 29)));
    // A key only in a comment is not found there.
    assert_eq!(
        FieldPath::root()
            .key("sim")
            .locate("// sim: 1\n(name: \"x\")"),
        None
    );
}
