//! The field path (`aircraft[1].controlSet.shape`) at a byte offset of JSON text, for the errors
//! of [`super::parse_json`].
//!
//! serde_json reports where in the text an error was detected; this scanner replays the text up
//! to there and names the field being read. Tracking the path during deserialisation instead
//! (the `serde_path_to_error` crate) wraps every visitor of every type and made up a tenth of
//! the gzipped wasm module; a replay costs one pass over the text, and only on an error.

/// One level of nesting at the error.
enum Frame {
    /// An object: `key` is the member being read (set from its key until the next `,`),
    /// `expect_key` whether the next string is a key.
    Object { key: Option<String>, expect_key: bool },
    /// An array: `index` of the element being read, `started` once that element's first
    /// character was seen (an error at `[` itself belongs to the array, not to element 0).
    Array { index: usize, started: bool },
}

/// What an error at the offset concerns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Subject {
    /// The text ended: the path where it stops.
    End,
    /// A character serde_json rejected: the offset is just past it, so the replay stops before
    /// it (a rejected `,` or `]` must not end the member or element it was found in).
    Syntax,
    /// A value (or key) of the wrong type or out of range: the offset is past it, or just
    /// before a `{` or `[` serde_json only peeked at.
    Value,
    /// A missing member of the object being read: the object's path. serde detects it at the
    /// object's closing brace, after its last member's value.
    MissingField,
}

/// The path of the field read at byte `offset` of `text` (clamped to its length), in the form
/// `a.b[2].c`; empty at the top level.
pub fn path_at(text: &str, offset: usize, subject: Subject) -> String {
    let offset = if subject == Subject::Syntax { offset.saturating_sub(1) } else { offset };
    let bytes = &text.as_bytes()[..offset.min(text.len())];
    let mut stack: Vec<Frame> = Vec::new();
    let mut closed_last = false;
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        i += 1;
        if c.is_ascii_whitespace() {
            continue;
        }
        closed_last = false;
        match c {
            b'{' | b'[' => {
                start_value(&mut stack);
                stack.push(if c == b'{' {
                    Frame::Object { key: None, expect_key: true }
                } else {
                    Frame::Array { index: 0, started: false }
                });
            }
            b'}' | b']' => {
                stack.pop();
                closed_last = true;
            }
            b',' => match stack.last_mut() {
                Some(Frame::Object { key, expect_key }) => (*key, *expect_key) = (None, true),
                Some(Frame::Array { index, started }) => (*index, *started) = (*index + 1, false),
                None => {}
            },
            b':' => {}
            b'"' => {
                let (start, end) = (i, string_end(bytes, i));
                i = (end + 1).min(bytes.len());
                match stack.last_mut() {
                    // A key counts once it is complete: a cut-off key names no field.
                    Some(Frame::Object { key, expect_key: expect @ true }) => {
                        (*key, *expect) = ((end < bytes.len()).then(|| unescaped(&bytes[start..end])), false);
                    }
                    _ => start_value(&mut stack),
                }
            }
            _ => start_value(&mut stack),
        }
    }
    // serde_json reports a wrong type of value it only peeked at (`{`, `[`) before that value,
    // and a rejected character where it expected an element: the element about to start is the
    // one concerned.
    let next = text.as_bytes()[bytes.len()..].iter().find(|c| !c.is_ascii_whitespace());
    let element_rule = matches!(subject, Subject::Value | Subject::Syntax);
    if let (true, Some(Frame::Array { started, .. }), Some(c)) = (element_rule, stack.last_mut(), next) {
        *started |= *c != b']';
    }
    if subject == Subject::MissingField && !closed_last {
        if let Some(Frame::Object { key, .. }) = stack.last_mut() {
            *key = None;
        }
    }
    render(&stack)
}

/// The byte offset of serde_json's (1-based) `line` and (0-based byte) `column`; `None` for an
/// error without a position (line 0).
pub fn offset_of(text: &str, line: usize, column: usize) -> Option<usize> {
    let line_start = match line {
        0 => return None,
        1 => 0,
        _ => text.match_indices('\n').nth(line - 2).map_or(text.len(), |(i, _)| i + 1),
    };
    Some(line_start + column)
}

fn start_value(stack: &mut [Frame]) {
    if let Some(Frame::Array { started, .. }) = stack.last_mut() {
        *started = true;
    }
}

/// The offset of the closing quote of the string whose opening quote is just before `start`
/// (the end of `bytes` if it does not close there).
fn string_end(bytes: &[u8], start: usize) -> usize {
    let mut i = start;
    while i < bytes.len() && bytes[i] != b'"' {
        i += if bytes[i] == b'\\' { 2 } else { 1 };
    }
    i.min(bytes.len())
}

/// A key as the scenario means it: its raw bytes with JSON escapes (`\u0061`) decoded.
fn unescaped(raw: &[u8]) -> String {
    let raw = String::from_utf8_lossy(raw).into_owned();
    if !raw.contains('\\') {
        return raw;
    }
    serde_json::from_str::<String>(&format!("\"{raw}\"")).unwrap_or(raw)
}

fn render(stack: &[Frame]) -> String {
    let mut path = String::new();
    for frame in stack {
        match frame {
            Frame::Object { key: Some(key), .. } => {
                if !path.is_empty() {
                    path.push('.');
                }
                path.push_str(key);
            }
            Frame::Array { index, started: true } => path.push_str(&format!("[{index}]")),
            _ => {}
        }
    }
    path
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(text: &str, marker: &str, subject: Subject) -> String {
        let offset = text.find(marker).unwrap() + marker.len();
        path_at(text, offset, subject)
    }

    #[test]
    fn names_members_and_elements() {
        let text = r#"{"a": {"b": [1, {"c": "x,}]\"y"}, 3]}, "d": 4}"#;
        assert_eq!(at(text, r#"{"a""#, Subject::Value), "a");
        assert_eq!(at(text, r#"{"b": ["#, Subject::End), "a.b");
        // A wrong type at a value serde_json only peeked at: the element about to start.
        assert_eq!(at(text, r#"{"b": ["#, Subject::Value), "a.b[0]");
        assert_eq!(at(text, r#"{"b": [1"#, Subject::Value), "a.b[0]");
        assert_eq!(at(text, r#""c": "x,}"#, Subject::Value), "a.b[1].c");
        assert_eq!(at(text, r#"\"y""#, Subject::Value), "a.b[1].c");
        assert_eq!(at(text, r#", 3"#, Subject::Value), "a.b[2]");
        assert_eq!(at(text, r#"3]"#, Subject::Value), "a.b");
        assert_eq!(at(text, r#"3]}"#, Subject::Value), "a");
        assert_eq!(at(text, r#""d": 4"#, Subject::Value), "d");
        assert_eq!(path_at(text, text.len(), Subject::Value), "");
    }

    #[test]
    fn a_missing_field_belongs_to_its_object() {
        let text = r#"{"a": [{"b": 1 }], "c": {"kind": "x"}}"#;
        // serde sees the brace of a struct ahead (not read), or after a buffered enum (read).
        assert_eq!(at(text, r#""b": 1 "#, Subject::MissingField), "a[0]");
        assert_eq!(at(text, r#""x"}"#, Subject::MissingField), "c");
        assert_eq!(at(text, r#""x"}}"#, Subject::MissingField), "");
    }

    #[test]
    fn truncated_text_names_the_field_it_stops_in() {
        let text = r#"{"a": {"bc": "unfinished"#;
        assert_eq!(path_at(text, text.len(), Subject::End), "a.bc");
        assert_eq!(path_at(text, 9, Subject::End), "a", "a cut-off key names no field");
        assert_eq!(path_at(r#"{"a": 1,"#, 8, Subject::End), "");
        assert_eq!(path_at("", 5, Subject::End), "");
    }

    #[test]
    fn a_rejected_character_belongs_to_the_member_it_was_found_in() {
        // serde_json's position is just past the character it rejected.
        let text = r#"{"a": {"b": , "c": [1, 0.]}}"#;
        assert_eq!(at(text, r#""b": ,"#, Subject::Syntax), "a.b");
        assert_eq!(at(text, r#"0.]"#, Subject::Syntax), "a.c[1]");
        assert_eq!(path_at(r#"{"\u0061": x"#, 12, Subject::Syntax), "a", "keys are unescaped");
    }

    #[test]
    fn offsets_count_bytes_from_the_line_start() {
        let text = "{\n  \"é\": 1,\n  \"b\": x\n}";
        let offset = offset_of(text, 3, 8).unwrap();
        assert_eq!(&text[offset - 1..offset], "x");
        assert_eq!(offset_of(text, 0, 3), None);
        assert_eq!(offset_of(text, 1, 2), Some(2));
    }
}
