//! The one error type of this crate, and the field paths that let a
//! validation error point at a line and column of the scenario file.

use std::fmt;
use std::path::PathBuf;

/// A path to a field in a scenario, e.g. `controllers[1].law.t_s`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct FieldPath(Vec<Segment>);

#[derive(Clone, Debug, PartialEq, Eq)]
enum Segment {
    Key(String),
    Index(usize),
}

impl FieldPath {
    /// The root (an empty path).
    pub fn root() -> Self {
        FieldPath(Vec::new())
    }

    /// This path with `.name` appended; `name` may itself be a dotted path
    /// with indices (`damping.linear[2]`), as other crates' errors report.
    pub fn key(&self, name: &str) -> Self {
        let mut out = self.clone();
        for part in name.split('.') {
            let (head, mut rest) = match part.find('[') {
                Some(i) => (&part[..i], &part[i..]),
                None => (part, ""),
            };
            if !head.is_empty() {
                out.0.push(Segment::Key(head.to_string()));
            }
            while rest.starts_with('[')
                && let Some(close) = rest.find(']')
            {
                if let Ok(i) = rest[1..close].parse() {
                    out.0.push(Segment::Index(i));
                }
                rest = &rest[close + 1..];
            }
        }
        out
    }

    /// This path with `[i]` appended.
    pub fn index(&self, i: usize) -> Self {
        let mut out = self.clone();
        out.0.push(Segment::Index(i));
        out
    }

    /// Where this field is written in `text` (1-based line and column).
    ///
    /// Walks the path through the RON text: a key is searched for within the
    /// current span (outside comments and strings), and an index narrows the
    /// span to that element of the list or tuple that follows. The deepest
    /// part found is reported; `None` when even the first key is absent (a
    /// defaulted field).
    pub fn locate(&self, text: &str) -> Option<(usize, usize)> {
        let code = code_mask(text);
        let (mut from, mut to) = (0usize, text.len());
        let mut found = None;
        for seg in &self.0 {
            match seg {
                Segment::Key(k) => match find_key(text, &code, from, to, k) {
                    Some((start, end)) => {
                        found = Some(start);
                        from = end;
                    }
                    None => break,
                },
                Segment::Index(n) => match element(text, &code, from, to, *n) {
                    Some((start, end)) => {
                        found = Some(start);
                        (from, to) = (start, end);
                    }
                    None => break,
                },
            }
        }
        found.map(|off| line_col(text, off))
    }
}

/// For each byte of `text`: true where it is code, false inside a comment
/// or a string literal.
fn code_mask(text: &str) -> Vec<bool> {
    let b = text.as_bytes();
    let mut mask = vec![true; b.len()];
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'/' && b.get(i + 1) == Some(&b'/') {
            while i < b.len() && b[i] != b'\n' {
                mask[i] = false;
                i += 1;
            }
        } else if b[i] == b'/' && b.get(i + 1) == Some(&b'*') {
            let close = text[i + 2..].find("*/").map_or(b.len(), |j| i + 2 + j + 2);
            mask[i..close].fill(false);
            i = close;
        } else if b[i] == b'"' {
            let mut j = i + 1;
            while j < b.len() && b[j] != b'"' {
                j += if b[j] == b'\\' { 2 } else { 1 };
            }
            let close = (j + 1).min(b.len());
            mask[i..close].fill(false);
            i = close;
        } else {
            i += 1;
        }
    }
    mask
}

/// The first occurrence in `from..to` of `key` written as a field (`key:`)
/// or a variant (`Key(`), in code.
fn find_key(
    text: &str,
    code: &[bool],
    from: usize,
    to: usize,
    key: &str,
) -> Option<(usize, usize)> {
    let bytes = text.as_bytes();
    let mut search = from;
    while let Some(rel) = text.get(search..to)?.find(key) {
        let start = search + rel;
        let end = start + key.len();
        search = end;
        let before_ok = start == 0 || !is_ident(bytes[start - 1]);
        let after_ok = end >= bytes.len() || !is_ident(bytes[end]);
        let next = text[end..to].trim_start();
        if before_ok && after_ok && code[start] && (next.starts_with(':') || next.starts_with('('))
        {
            return Some((start, end));
        }
    }
    None
}

/// The span of element `n` of the first list or tuple opening after `from`.
fn element(text: &str, code: &[bool], from: usize, to: usize, n: usize) -> Option<(usize, usize)> {
    let b = text.as_bytes();
    let open = (from..to).find(|&i| code[i] && (b[i] == b'[' || b[i] == b'('))?;
    let (mut depth, mut index, mut start) = (0usize, 0usize, open + 1);
    for i in open..to {
        if !code[i] {
            continue;
        }
        match b[i] {
            b'[' | b'(' | b'{' => depth += 1,
            b']' | b')' | b'}' => {
                depth -= 1;
                if depth == 0 {
                    return (index == n).then(|| trim_span(text, code, start, i));
                }
            }
            b',' if depth == 1 => {
                if index == n {
                    return Some(trim_span(text, code, start, i));
                }
                index += 1;
                start = i + 1;
            }
            _ => {}
        }
    }
    None
}

/// `start..end` without the white space and comments it starts with.
fn trim_span(text: &str, code: &[bool], mut start: usize, end: usize) -> (usize, usize) {
    let b = text.as_bytes();
    while start < end && (b[start].is_ascii_whitespace() || !code[start]) {
        start += 1;
    }
    (start, end)
}

fn is_ident(b: u8) -> bool {
    b.is_ascii_alphanumeric() || b == b'_'
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let line = text[..offset].matches('\n').count() + 1;
    let col = offset - text[..offset].rfind('\n').map_or(0, |i| i + 1) + 1;
    (line, col)
}

impl fmt::Display for FieldPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, s) in self.0.iter().enumerate() {
            match s {
                Segment::Key(k) if i == 0 => write!(f, "{k}")?,
                Segment::Key(k) => write!(f, ".{k}")?,
                Segment::Index(n) => write!(f, "[{n}]")?,
            }
        }
        Ok(())
    }
}

/// What can go wrong loading, validating or writing a scenario's results.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ScenarioError {
    /// The file could not be read or an output could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The file is not valid RON for a scenario (syntax, unknown or missing
    /// field, wrong type).
    #[error("{path}:{line}:{col}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        col: usize,
        /// RON's message.
        message: String,
    },
    /// A value parsed but is out of range.
    #[error("{}`{field}` = {value}: {reason}", location_prefix(path, *location))]
    Invalid {
        /// The field path, e.g. `controllers[1].law.t_s`.
        field: String,
        /// The offending value, as text.
        value: String,
        /// What was expected.
        reason: String,
        /// The file, once known.
        path: Option<PathBuf>,
        /// 1-based line and column of the field, once located.
        location: Option<(usize, usize)>,
    },
    /// Writing a figure failed.
    #[error(transparent)]
    Plot(#[from] plots::PlotError),
    /// Serialising an output failed.
    #[error("writing {path}: {message}")]
    Output {
        /// The file.
        path: PathBuf,
        /// What failed.
        message: String,
    },
}

fn location_prefix(path: &Option<PathBuf>, location: Option<(usize, usize)>) -> String {
    match (path, location) {
        (Some(p), Some((l, c))) => format!("{}:{l}:{c}: ", p.display()),
        (Some(p), None) => format!("{}: ", p.display()),
        (None, Some((l, c))) => format!("line {l}, column {c}: "),
        (None, None) => String::new(),
    }
}

impl ScenarioError {
    /// An out-of-range value at `field`.
    pub fn invalid(field: FieldPath, value: impl fmt::Display, reason: impl Into<String>) -> Self {
        ScenarioError::Invalid {
            field: field.to_string(),
            value: value.to_string(),
            reason: reason.into(),
            path: None,
            location: None,
        }
    }

    /// The field path of an [`ScenarioError::Invalid`], if it is one.
    pub fn field(&self) -> Option<&str> {
        match self {
            ScenarioError::Invalid { field, .. } => Some(field),
            _ => None,
        }
    }

    /// Attaches the file and, for an `Invalid`, the line and column of its
    /// field in `text`.
    pub(crate) fn with_source(self, file: &std::path::Path, text: &str) -> Self {
        match self {
            ScenarioError::Invalid {
                field,
                value,
                reason,
                location,
                ..
            } => ScenarioError::Invalid {
                // `a/b` is a ratio, not a key: point at `a`.
                location: location.or_else(|| {
                    FieldPath::root()
                        .key(&field.replace("a/b", "a"))
                        .locate(text)
                }),
                field,
                value,
                reason,
                path: Some(file.to_path_buf()),
            },
            other => other,
        }
    }

    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        ScenarioError::Io {
            path: path.into(),
            source,
        }
    }
}

/// Converts another crate's validation error into an `Invalid` at `base`.
pub(crate) fn from_model(base: &FieldPath, e: airship_model::ModelError) -> ScenarioError {
    match e {
        airship_model::ModelError::InvalidParam {
            field,
            value,
            reason,
        } => ScenarioError::invalid(base.key(field), value, reason),
        other => ScenarioError::invalid(base.clone(), "?", other.to_string()),
    }
}

pub(crate) fn from_control(base: &FieldPath, e: controllers::ControlError) -> ScenarioError {
    use controllers::ControlError;
    match e {
        ControlError::InvalidParam {
            field,
            value,
            reason,
            ..
        } => ScenarioError::invalid(base.key(field), value, reason),
        ControlError::Manifold { source, .. } => from_manifold(base, source),
        ControlError::Model(m) => from_model(&FieldPath::root().key("airship"), m),
        other => ScenarioError::invalid(base.clone(), "?", other.to_string()),
    }
}

pub(crate) fn from_manifold(
    base: &FieldPath,
    e: sliding_manifolds::ManifoldError,
) -> ScenarioError {
    use sliding_manifolds::ManifoldError;
    match e {
        ManifoldError::InvalidParam {
            field,
            value,
            reason,
        } => ScenarioError::invalid(base.key(field), value, reason),
        other => ScenarioError::invalid(base.clone(), "?", other.to_string()),
    }
}

pub(crate) fn from_disturbance(
    base: &FieldPath,
    e: disturbances::DisturbanceError,
) -> ScenarioError {
    use disturbances::DisturbanceError;
    match e {
        DisturbanceError::InvalidParam {
            field,
            value,
            reason,
        } => ScenarioError::invalid(base.key(&field), value, reason),
        DisturbanceError::DuplicateParam { field, param } => {
            ScenarioError::invalid(base.key(&field), param, "listed twice")
        }
        DisturbanceError::Model(m) => from_model(&FieldPath::root().key("airship"), m),
        other => ScenarioError::invalid(base.clone(), "?", other.to_string()),
    }
}
