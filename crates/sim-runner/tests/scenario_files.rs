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

#[test]
fn field_paths_walk_list_elements_not_key_counts() {
    // Entry 0 lacks the optional field, entry 2 has it: controllers[1] must
    // point into entry 1, and strings or comments must not match.
    let text = "(\n  description: \"controllers: none, see http://x\",\n  controllers: [\n    (label: \"a\"), // paper_convergence_s: 1\n    (label: \"b\",\n     paper_convergence_s: -1.0),\n    (label: \"c\", paper_convergence_s: 2.0),\n  ],\n)";
    let p = FieldPath::root()
        .key("controllers")
        .index(1)
        .key("paper_convergence_s");
    assert_eq!(p.locate(text), Some((6, 6)));
    let p = FieldPath::root().key("controllers").index(2).key("label");
    assert_eq!(p.locate(text), Some((7, 6)));
    // An index into a tuple: the element itself.
    let t = "(lambda2: (0.001, NaN, 0.002))";
    assert_eq!(FieldPath::root().key("lambda2[1]").locate(t), Some((1, 19)));
    // An index past the end: the list itself is the best place.
    assert_eq!(
        FieldPath::root().key("controllers").index(9).locate(text),
        Some((3, 3))
    );
}
