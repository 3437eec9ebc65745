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

/// Failing texts compared with `serde_path_to_error`, and those whose paths disagree.
#[derive(Default)]
struct Tally {
    checked: usize,
    mismatches: Vec<String>,
}

impl Tally {
    /// Compares the engine's error path for `text` with the reference by `agrees`; a text that
    /// parses is skipped.
    fn compare(&mut self, label: impl FnOnce() -> String, text: &str, agrees: fn(&str, &str) -> bool) {
        let Some(expected) = reference_path(text) else { return };
        let got = parse_scenario(text).unwrap_err().path;
        self.checked += 1;
        if !agrees(&got, &expected) {
            self.mismatches.push(format!("{}: got {got:?}, serde_path_to_error {expected:?}", label()));
        }
    }

    fn assert_agreed(&self, at_least: usize, what: &str) {
        let (checked, shown) = (self.checked, &self.mismatches[..self.mismatches.len().min(40)]);
        assert!(checked > at_least, "only {checked} failing {what}");
        assert!(
            self.mismatches.is_empty(),
            "{} of {checked} differ:\n{}",
            self.mismatches.len(),
            shown.join("\n")
        );
    }
}

/// Both shipped scenarios, compact and pretty.
fn shipped_texts() -> Vec<(&'static str, String)> {
    shipped()
        .into_iter()
        .flat_map(|(name, v)| {
            [serde_json::to_string(&v).unwrap(), serde_json::to_string_pretty(&v).unwrap()].map(|t| (name, t))
        })
        .collect()
}

#[test]
fn error_paths_match_serde_path_to_error_on_mutations() {
    let mut tally = Tally::default();
    for (name, v) in shipped() {
        for (label, text) in mutations(&v) {
            tally.compare(|| format!("{name}: {label}"), &text, |got, expected| got == expected);
        }
    }
    tally.assert_agreed(500, "mutations");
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

/// Byte offsets of `text` every `step`, on character boundaries.
fn places(text: &str, step: usize) -> Vec<usize> {
    (0..text.len()).step_by(step).filter(|&i| text.is_char_boundary(i)).collect()
}

/// Cut texts end in a syntax error; the path names where the text stops.
#[test]
fn error_paths_match_serde_path_to_error_on_truncations() {
    let mut tally = Tally::default();
    for (name, text) in shipped_texts() {
        for cut in places(&text, 7) {
            tally.compare(|| format!("{name} cut at {cut}"), &text[..cut], names_at_least);
        }
    }
    tally.assert_agreed(500, "cuts");
}

/// One-character edits inside the text (deleted, or a `,`, `]`, `:` or `x` put before it):
/// mostly syntax errors, where serde_json's position is just past the rejected character.
#[test]
fn error_paths_match_serde_path_to_error_on_edits() {
    let mut tally = Tally::default();
    for (name, text) in shipped_texts() {
        for at in places(&text, 5) {
            let next = text[at..].chars().next().map_or(0, char::len_utf8);
            let mut edits = vec![format!("{}{}", &text[..at], &text[at + next..])];
            edits.extend([",", "]", ":", "x"].map(|c| format!("{}{c}{}", &text[..at], &text[at..])));
            for edited in edits {
                tally.compare(|| format!("{name} edited at {at}"), &edited, names_at_least);
            }
        }
    }
    tally.assert_agreed(2000, "edits");
}
