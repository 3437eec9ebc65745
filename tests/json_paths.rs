//! The error paths of `parse_scenario` (replayed from serde_json's error position, see
//! `src/scenario/json_path.rs`) against `serde_path_to_error`, which tracks the path during
//! deserialisation and is what the engine used before (a dev-dependency only: it does not reach
//! the wasm module). Every input is a mutation of a shipped scenario: each member removed, given
//! a value of the wrong type, joined by an unknown member, and the text cut at many places.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use reachguard::scenario::{parse_scenario, Scenario};
use serde_json::Value;

/// `serde_path_to_error`'s path of the first error in `text`, in the engine's form (`""` at the
/// top level, where it writes `.`; also `""` where a syntax error left it no path, `?`).
fn reference_path(text: &str) -> Option<String> {
    let mut de = serde_json::Deserializer::from_str(text);
    match serde_path_to_error::deserialize::<_, Scenario>(&mut de) {
        Ok(_) => de.end().err().map(|_| String::new()),
        Err(e) => Some(match e.path().to_string() {
            p if p == "." || p == "?" => String::new(),
            p => p,
        }),
    }
}

fn shipped() -> Vec<(&'static str, Value)> {
    ["quadrotor-pair", "fixedwing-pair"]
        .into_iter()
        .map(|name| {
            let path = format!("{}/scenarios/{name}.json", env!("CARGO_MANIFEST_DIR"));
            (name, serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap())
        })
        .collect()
}

/// Every member's location in `v` (object key paths and array indices), depth first.
fn locations(v: &Value, here: &mut Vec<Step>, out: &mut Vec<Vec<Step>>) {
    match v {
        Value::Object(map) => {
            for (k, child) in map {
                here.push(Step::Key(k.clone()));
                out.push(here.clone());
                locations(child, here, out);
                here.pop();
            }
        }
        Value::Array(items) => {
            for (i, child) in items.iter().enumerate().take(3) {
                here.push(Step::Index(i));
                out.push(here.clone());
                locations(child, here, out);
                here.pop();
            }
        }
        _ => {}
    }
}

#[derive(Clone, Debug)]
enum Step {
    Key(String),
    Index(usize),
}

fn at<'a>(v: &'a mut Value, steps: &[Step]) -> &'a mut Value {
    steps.iter().fold(v, |v, s| match s {
        Step::Key(k) => &mut v[k.as_str()],
        Step::Index(i) => &mut v[*i],
    })
}

/// The mutated texts: compact and pretty, so positions at line ends are covered too.
fn mutations(v: &Value) -> Vec<(String, String)> {
    let mut places = Vec::new();
    locations(v, &mut Vec::new(), &mut places);
    let mut out = Vec::new();
    let mut push = |label: String, m: Value| {
        out.push((format!("{label} (compact)"), serde_json::to_string(&m).unwrap()));
        out.push((format!("{label} (pretty)"), serde_json::to_string_pretty(&m).unwrap()));
    };
    for place in &places {
        let (parent, last) = place.split_at(place.len() - 1);
        for (name, wrong) in [
            ("a string", Value::from("x")),
            ("an object", serde_json::json!({})),
            ("a list", serde_json::json!([true])),
        ] {
            let mut m = v.clone();
            *at(&mut m, place) = wrong;
            push(format!("{place:?} is {name}"), m);
        }
        let mut m = v.clone();
        match (&last[0], at(&mut m, parent)) {
            (Step::Key(k), Value::Object(map)) => {
                map.remove(k);
                map.insert("unknownMember".into(), Value::from(1));
            }
            (Step::Index(i), Value::Array(items)) => {
                items.remove(*i);
            }
            _ => continue,
        }
        push(format!("{place:?} removed, an unknown member beside it"), m);
    }
    out
}

#[test]
fn error_paths_match_serde_path_to_error_on_mutations() {
    let mut checked = 0;
    let mut mismatches = Vec::new();
    for (name, v) in shipped() {
        for (label, text) in mutations(&v) {
            let Some(expected) = reference_path(&text) else { continue };
            let got = parse_scenario(&text).unwrap_err().path;
            checked += 1;
            if got != expected {
                mismatches.push(format!("{name}: {label}: got {got:?}, serde_path_to_error {expected:?}"));
            }
        }
    }
    assert!(checked > 500, "only {checked} failing mutations");
    assert!(mismatches.is_empty(), "{} of {checked} differ:\n{}", mismatches.len(), mismatches.join("\n"));
}

/// Whether `ours` names the place `reference` does or a place inside it. At the end of a cut
/// text `serde_path_to_error` often stops early: it writes `?` for a member whose key it has
/// read but whose value has not begun, and it names no array element (`center` where the text
/// stops in `center[3]`); the engine names both.
fn names_at_least(ours: &str, reference: &str) -> bool {
    let reference = reference.trim_end_matches('?').trim_end_matches('.');
    ours == reference
        || reference.is_empty()
        || ours.strip_prefix(reference).is_some_and(|rest| rest.starts_with('.') || rest.starts_with('['))
}

/// Cut texts end in a syntax error; the path names where the text stops.
#[test]
fn error_paths_match_serde_path_to_error_on_truncations() {
    let mut mismatches = Vec::new();
    let mut checked = 0;
    for (name, v) in shipped() {
        for text in [serde_json::to_string(&v).unwrap(), serde_json::to_string_pretty(&v).unwrap()] {
            let cuts: Vec<usize> = (0..text.len()).step_by(7).filter(|&i| text.is_char_boundary(i)).collect();
            for cut in cuts {
                let Some(expected) = reference_path(&text[..cut]) else { continue };
                let got = parse_scenario(&text[..cut]).unwrap_err().path;
                checked += 1;
                if !names_at_least(&got, &expected) {
                    mismatches
                        .push(format!("{name} cut at {cut}: got {got:?}, serde_path_to_error {expected:?}"));
                }
            }
        }
    }
    assert!(checked > 500, "only {checked} cuts");
    assert!(mismatches.is_empty(), "{} of {checked} differ:\n{}", mismatches.len(), mismatches.join("\n"));
}

/// One-character edits inside the text (deleted, or a `,`, `]`, `:` or `x` put before it):
/// mostly syntax errors, where serde_json's position is just past the rejected character.
#[test]
fn error_paths_match_serde_path_to_error_on_edits() {
    let mut mismatches = Vec::new();
    let mut checked = 0;
    for (name, v) in shipped() {
        for text in [serde_json::to_string(&v).unwrap(), serde_json::to_string_pretty(&v).unwrap()] {
            let places: Vec<usize> =
                (0..text.len()).step_by(5).filter(|&i| text.is_char_boundary(i)).collect();
            for at in places {
                let next = text[at..].chars().next().map_or(0, char::len_utf8);
                let mut edits = vec![format!("{}{}", &text[..at], &text[at + next..])];
                edits.extend([",", "]", ":", "x"].map(|c| format!("{}{c}{}", &text[..at], &text[at..])));
                for edited in edits {
                    let Some(expected) = reference_path(&edited) else { continue };
                    let got = parse_scenario(&edited).unwrap_err().path;
                    checked += 1;
                    if !names_at_least(&got, &expected) {
                        mismatches.push(format!(
                            "{name} edited at {at}: got {got:?}, serde_path_to_error {expected:?}"
                        ));
                    }
                }
            }
        }
    }
    assert!(checked > 2000, "only {checked} edits");
    assert!(
        mismatches.is_empty(),
        "{} of {checked} differ:\n{}",
        mismatches.len(),
        mismatches[..mismatches.len().min(40)].join("\n")
    );
}
