//! No input makes the case crate panic: random text, and random one-character edits of every good
//! fixture, give `Ok` or `Err` from `parse`.

use std::path::{Path, PathBuf};

use proptest::prelude::*;

fn good_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/good")
}

fn good_texts() -> Vec<String> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(good_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    paths.sort();
    paths
        .iter()
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect()
}

/// Characters that matter to TOML and to the schema, and some that do not.
fn edit_char() -> impl Strategy<Value = char> {
    prop_oneof![
        3 => prop::sample::select(vec![
            '[', ']', '{', '}', '"', '\'', '=', ',', '.', '-', '+', 'e', '0', '1', '5', '9', ' ',
            '\n', '#', '_', 'x', 'm', 's', '/', '^', '\\', 'i', 'n', 'f', 'a',
        ]),
        1 => any::<char>(),
    ]
}

#[derive(Clone, Debug)]
enum Edit {
    Replace(usize, char),
    Insert(usize, char),
    Delete(usize),
}

fn apply(text: &str, edit: &Edit) -> String {
    let mut chars: Vec<char> = text.chars().collect();
    match *edit {
        Edit::Replace(i, c) => {
            let i = i % chars.len();
            chars[i] = c;
        }
        Edit::Insert(i, c) => {
            let i = i % (chars.len() + 1);
            chars.insert(i, c);
        }
        Edit::Delete(i) => {
            let i = i % chars.len();
            chars.remove(i);
        }
    }
    chars.into_iter().collect()
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), edit_char()).prop_map(|(i, c)| Edit::Replace(i, c)),
        (any::<usize>(), edit_char()).prop_map(|(i, c)| Edit::Insert(i, c)),
        any::<usize>().prop_map(Edit::Delete),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 600, ..ProptestConfig::default() })]

    #[test]
    fn one_character_edits_of_good_cases_never_panic(which in any::<usize>(), e in edit()) {
        let texts = good_texts();
        let text = apply(&texts[which % texts.len()], &e);
        let _ = repose_case::parse(&text, &good_dir(), "mutated");
    }

    #[test]
    fn random_text_never_panics(text in any::<String>()) {
        let _ = repose_case::parse(&text, &good_dir(), "random");
    }

    #[test]
    fn random_toml_like_text_never_panics(
        lines in prop::collection::vec(
            (
                prop::sample::select(vec![
                    "[simulation]", "[contact]", "[materials.a]", "[[interactions]]",
                    "[shapes.s]", "[[particles]]", "[[walls]]", "[output]", "[[particle_files]]",
                    "duration", "time_step", "density", "youngs_modulus", "poisson_ratio",
                    "materials", "restitution", "spheres", "shape", "material", "position",
                    "name", "plane", "cylinder", "cone", "disk", "mesh", "tangential", "rolling",
                    "orientation", "file", "states", "remove_at",
                ]),
                prop::sample::select(vec![
                    "", " = 1", " = -1", " = 0", " = 1e-300", " = 1e300", " = \"6 mm\"",
                    " = \"5 s\"", " = \"auto\"", " = [0, 0, 0]", " = [[0, 0, 0, 0.01]]",
                    " = [\"a\", \"a\"]", " = \"a\"", " = \"s\"", " = { point = [0,0,0], normal = [0,0,1] }",
                    " = inf", " = nan", " = true", " = \"mindlin-no-slip\"", " = \"none\"",
                    " = [0, 0, 0, 0]", " = { every = 1 }", " = \"column-small.csv\"",
                ]),
            ),
            0..40,
        )
    ) {
        let text: String = lines.iter().map(|(k, v)| format!("{k}{v}\n")).collect();
        let _ = repose_case::parse(&text, &good_dir(), "generated");
    }
}

/// Every edit at every position of the minimal case, with a few characters: exhaustive, small.
#[test]
fn every_position_of_the_minimal_case_survives_edits() {
    let text = std::fs::read_to_string(good_dir().join("minimal.toml")).unwrap();
    let n = text.chars().count();
    for i in 0..n {
        for c in ['"', '[', '0', '\n'] {
            let _ = repose_case::parse(&apply(&text, &Edit::Replace(i, c)), &good_dir(), "m");
        }
        let _ = repose_case::parse(&apply(&text, &Edit::Delete(i)), &good_dir(), "m");
    }
}
