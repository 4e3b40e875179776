//! The scenario loader never panics: random text and mutated copies of every bundled scenario
//! give a scenario or an error (proptest; failing cases are kept in tests/fuzz_loader.proptest-regressions).

mod common;

use std::path::Path;

use ecoswarm::scenario::parse_scenario;
use proptest::prelude::*;

fn bundled() -> Vec<String> {
    ["scenarios/paper/static.ron", "scenarios/paper/dynamic_s3.ron", "scenarios/scale/tree_depth3.ron"]
        .iter()
        .map(|f| std::fs::read_to_string(common::scenario(f)).unwrap())
        .collect()
}

/// One edit of a text: (position as a fraction of its length, what to do, text to put there).
#[derive(Debug, Clone)]
enum Edit {
    Delete(f64, usize),
    Insert(f64, String),
    /// Replaces the number at or after the position.
    Number(f64, String),
}

fn apply(src: &str, edits: &[Edit]) -> String {
    let mut s: Vec<char> = src.chars().collect();
    for e in edits {
        let at = |f: f64, s: &Vec<char>| ((f * s.len() as f64) as usize).min(s.len());
        match e {
            Edit::Delete(f, n) => {
                let i = at(*f, &s);
                let j = (i + n).min(s.len());
                s.drain(i..j);
            }
            Edit::Insert(f, t) => {
                let i = at(*f, &s);
                s.splice(i..i, t.chars());
            }
            Edit::Number(f, t) => {
                let i = at(*f, &s);
                if let Some(start) = (i..s.len()).find(|&k| s[k].is_ascii_digit()) {
                    let end = (start..s.len()).find(|&k| !(s[k].is_ascii_digit() || s[k] == '.')).unwrap_or(s.len());
                    s.splice(start..end, t.chars());
                }
            }
        }
    }
    s.into_iter().collect()
}

fn edit() -> impl Strategy<Value = Edit> {
    let number = prop_oneof![
        Just("0".to_string()),
        Just("-1".to_string()),
        Just("1e39".to_string()),
        Just("NaN".to_string()),
        Just("inf".to_string()),
        Just("4294967295".to_string()),
        Just("18446744073709551616".to_string()),
        (0u32..100_000).prop_map(|n| n.to_string()),
        (-1.0e6f64..1.0e6).prop_map(|x| format!("{x}")),
    ];
    prop_oneof![
        (0.0..1.0f64, 1usize..40).prop_map(|(f, n)| Edit::Delete(f, n)),
        (0.0..1.0f64, "[(),:\\[\\]a-z_0-9. \"-]{1,12}").prop_map(|(f, t)| Edit::Insert(f, t)),
        (0.0..1.0f64, number).prop_map(|(f, t)| Edit::Number(f, t)),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn random_text_never_panics(src in "\\PC{0,400}") {
        let _ = parse_scenario(Path::new("fuzz.ron"), &src);
    }

    #[test]
    fn mutated_scenarios_never_panic(which in 0usize..3, edits in prop::collection::vec(edit(), 1..4)) {
        let src = apply(&bundled()[which], &edits);
        match parse_scenario(Path::new("fuzz.ron"), &src) {
            Ok(_) => {}
            // Every error names a place.
            Err(e) => prop_assert!(e.to_string().starts_with("fuzz.ron"), "{e}"),
        }
    }
}
