//! [`ModelError`], and the translation of serde's errors into it: the file, the line and column,
//! the body or joint (by name), and the field.

use serde_json::Value;
use std::fmt;

/// A rejected model file.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelError {
    /// File the model came from (or `<memory>`); empty for a model already in memory.
    pub file: String,
    /// Line (1-based) of a malformed or wrongly typed value, when the JSON reader knows it
    /// (`u32` keeps the error small; a longer file has no line number).
    pub line: Option<u32>,
    /// Column (1-based) on that line.
    pub column: Option<u32>,
    /// Where in the model: `body 'arm_L'`, `body 'arm_L' joint 'm_L'`, `coordinates`, `gait`,
    /// `aero`, … or empty.
    pub location: String,
    /// The offending field (`inertia.xy`, `angles.p_L.amplitude`, …), or empty.
    pub field: String,
    /// What is wrong.
    pub message: String,
}

impl ModelError {
    /// An error without a position in the text (found by the validation pass).
    pub(crate) fn at(file: &str, location: &str, field: &str, message: impl Into<String>) -> Self {
        ModelError {
            file: file.to_string(),
            line: None,
            column: None,
            location: location.to_string(),
            field: field.to_string(),
            message: message.into(),
        }
    }
}

/// `file:line:col: location: field 'f': message` (the form editors jump to); the parts that
/// are unknown are left out.
impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut sep = "";
        if !self.file.is_empty() {
            write!(f, "{}", self.file)?;
            if let Some(line) = self.line {
                write!(f, ":{line}")?;
                if let Some(col) = self.column {
                    write!(f, ":{col}")?;
                }
            }
            sep = ": ";
        }
        if !self.location.is_empty() {
            write!(f, "{sep}{}", self.location)?;
            sep = ": ";
        }
        if !self.field.is_empty() {
            write!(f, "{sep}field '{}'", self.field)?;
            sep = ": ";
        }
        write!(f, "{sep}{}", self.message)
    }
}

impl std::error::Error for ModelError {}

/// Translates a serde error on the model text into a [`ModelError`]. `text` is only used to
/// name bodies and joints by their `name` (read leniently; an unreadable or unsafe name falls
/// back to `body #i`).
pub(crate) fn from_serde(
    file: &str,
    text: &str,
    err: serde_path_to_error::Error<serde_json::Error>,
) -> ModelError {
    let path: Vec<Segment> = err
        .path()
        .iter()
        .map(|s| match s {
            serde_path_to_error::Segment::Seq { index } => Segment::Index(*index),
            serde_path_to_error::Segment::Map { key } => Segment::Key(key.clone()),
            serde_path_to_error::Segment::Enum { variant } => Segment::Key(variant.clone()),
            serde_path_to_error::Segment::Unknown => Segment::Key("?".into()),
        })
        .collect();
    translate(file, text, path, err.into_inner())
}

/// A serde_json error outside any value (trailing characters).
pub(crate) fn from_json(file: &str, err: serde_json::Error) -> ModelError {
    translate(file, "", Vec::new(), err)
}

fn translate(file: &str, text: &str, path: Vec<Segment>, inner: serde_json::Error) -> ModelError {
    let (line, column) = (inner.line(), inner.column());
    let mut message = inner.to_string();
    // serde_json appends the position; it is reported in its own fields.
    let suffix = format!(" at line {line} column {column}");
    if let Some(stripped) = message.strip_suffix(&suffix) {
        message = stripped.to_string();
    }
    let known = line > 0;
    let position = |e: ModelError| ModelError {
        line: u32::try_from(line).ok().filter(|_| known),
        column: u32::try_from(column).ok().filter(|_| known),
        ..e
    };
    if !inner.is_data() {
        // Syntax (malformed JSON, a number out of range) or a truncated file.
        return position(ModelError::at(
            file,
            "",
            "",
            format!("malformed JSON: {message}"),
        ));
    }
    let mut path = path;
    // Errors about a key of an object (unknown, duplicate or missing) name the key.
    let (key_message, key) = key_error(&message);
    let keyed = key.is_some();
    if let Some(key) = key {
        if !matches!(path.last(), Some(Segment::Key(k)) if *k == key) {
            path.push(Segment::Key(key));
        }
        message = key_message;
    }
    let full = path.clone();
    if !keyed {
        message = plain(&message);
        // An entry of an array: name the array, say which entry.
        if let Some(Segment::Index(i)) = path.last().cloned()
            && path.len() > 1
            && !matches!(path.get(path.len() - 2), Some(Segment::Key(k)) if k == "bodies" || k == "joints" || k == "surfaces")
        {
            path.pop();
            message = format!("entry {i}: {message}");
        }
    }
    let (location, _) = locate(text, &full);
    let (_, field) = locate(text, &path);
    position(ModelError::at(file, &location, &field, message))
}

#[derive(Clone, Debug, PartialEq)]
enum Segment {
    Index(usize),
    Key(String),
}

/// The body/joint/section an error path points into, and the field inside it.
fn locate(text: &str, path: &[Segment]) -> (String, String) {
    let lenient: Option<Value> = serde_json::from_str(text).ok();
    let name_of = |v: Option<&Value>| -> Option<String> {
        v.and_then(|v| v.get("name"))
            .and_then(Value::as_str)
            .filter(|n| crate::is_safe_identifier(n))
            .map(str::to_string)
    };
    match path {
        [Segment::Key(b), Segment::Index(i), rest @ ..] if b == "bodies" => {
            let body_v = lenient.as_ref().and_then(|v| v.get("bodies")?.get(*i));
            let mut loc = match name_of(body_v) {
                Some(n) => format!("body '{n}'"),
                None => format!("body #{i}"),
            };
            let rest = match rest {
                [Segment::Key(j), Segment::Index(k), tail @ ..] if j == "joints" => {
                    match name_of(body_v.and_then(|b| b.get("joints")?.get(*k))) {
                        Some(n) => loc.push_str(&format!(" joint '{n}'")),
                        None => loc.push_str(&format!(" joint #{k}")),
                    }
                    tail
                }
                other => other,
            };
            (loc, join(rest))
        }
        [Segment::Key(s), rest @ ..]
            if crate::SECTIONS.contains(&s.as_str()) && !rest.is_empty() =>
        {
            (s.clone(), join(rest))
        }
        [Segment::Key(s), Segment::Index(_), ..] if s == "coordinates" => (s.clone(), s.clone()),
        _ => (String::new(), join(path)),
    }
}

/// `a.b[2].c`.
fn join(path: &[Segment]) -> String {
    let mut out = String::new();
    for s in path {
        match s {
            Segment::Index(i) => out.push_str(&format!("[{i}]")),
            Segment::Key(k) => {
                if !out.is_empty() {
                    out.push('.');
                }
                out.push_str(k);
            }
        }
    }
    out
}

/// serde's messages about one key of an object, as (our message, the key).
fn key_error(message: &str) -> (String, Option<String>) {
    let quoted = |rest: &str| -> Option<(String, String)> {
        let rest = rest.strip_prefix('`')?;
        let end = rest.find('`')?;
        Some((rest[..end].to_string(), rest[end + 1..].to_string()))
    };
    if let Some((key, tail)) = message.strip_prefix("unknown field ").and_then(quoted) {
        let expected = tail.trim_start_matches(", ").replace('`', "'");
        return (format!("unknown field; {expected}"), Some(key));
    }
    for prefix in ["duplicate field ", "duplicate key "] {
        if let Some((key, _)) = message.strip_prefix(prefix).and_then(quoted) {
            return (
                "duplicate key: each key may appear only once in an object".into(),
                Some(key),
            );
        }
    }
    if let Some((key, _)) = message.strip_prefix("missing field ").and_then(quoted) {
        return ("missing".into(), Some(key));
    }
    (message.to_string(), None)
}

/// serde's `invalid type: X, expected Y` and `invalid length N, expected Y` in the words of the
/// rest of the validation (`must be a number, got string "x"`).
fn plain(message: &str) -> String {
    let nice = |expected: &str| -> String {
        match expected {
            "f64" => "a number".into(),
            "u64" | "usize" | "u32" => "a non-negative integer".into(),
            "a sequence" => "an array".into(),
            "a boolean" => "true or false".into(),
            e => e
                .strip_prefix("an array of length ")
                .map(|n| format!("an array of {n} numbers"))
                .unwrap_or_else(|| e.to_string()),
        }
    };
    if let Some(rest) = message.strip_prefix("invalid type: ")
        && let Some((got, expected)) = rest.split_once(", expected ")
    {
        return format!("must be {}, got {got}", nice(expected));
    }
    if let Some(rest) = message.strip_prefix("invalid length ")
        && let Some((n, expected)) = rest.split_once(", expected ")
    {
        return format!("must be {}, got {n} entries", nice(expected));
    }
    if let Some(rest) = message.strip_prefix("invalid value: ")
        && let Some((got, expected)) = rest.split_once(", expected ")
    {
        return format!("must be {}, got {got}", nice(expected));
    }
    if let Some(rest) = message.strip_prefix("unknown variant ")
        && let Some((got, expected)) = rest.split_once(", expected ")
    {
        return format!("must be {}, got {got}", expected.replace('`', "\""));
    }
    message.to_string()
}
