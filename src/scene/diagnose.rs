//! Parse errors made readable: one line with the line and column and the key there, and
//! for an unknown key or value the table it is in, the key meant where one is close, and
//! the keys there are. After `--set` overrides, the override that set the key is named.

use std::path::Path;
use std::sync::OnceLock;

use serde::de::DeserializeOwned;
use serde::Deserialize;
use toml_edit::{Item, TableLike, Value};

use super::{file, Overrides};
use crate::error::Error;

/// A parser's error, with what is needed to place it.
pub enum ParseError<'a> {
    /// From parsing TOML text (has a span).
    Toml(toml::de::Error),
    /// From parsing JSON text (has a line and column), and the key it is at (`light[1].cutoff`;
    /// empty where none is known).
    Json(serde_json::Error, String),
    /// From reading the scene after these `--set` overrides (no place in the text).
    Overrides(toml::de::Error, &'a Overrides),
}

impl ParseError<'_> {
    /// The parser's message, without its place.
    pub fn message(&self) -> String {
        match self {
            ParseError::Toml(e) | ParseError::Overrides(e, _) => e.message().to_string(),
            ParseError::Json(e, _) => {
                let full = e.to_string();
                let suffix = format!(" at line {} column {}", e.line(), e.column());
                full.strip_suffix(&suffix).unwrap_or(&full).to_string()
            }
        }
    }
}

/// 1-based line and column (in characters) of byte `offset` of `bytes`.
pub fn line_column(bytes: &[u8], offset: usize) -> (usize, usize) {
    let before = &bytes[..offset.min(bytes.len())];
    let line_start = before
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |i| i + 1);
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    // Count characters, not bytes: skip UTF-8 continuation bytes.
    let column = before[line_start..]
        .iter()
        .filter(|&&b| (b & 0xc0) != 0x80)
        .count()
        + 1;
    (line, column)
}

/// The error for a scene file `path` holding `text` that did not parse.
pub fn explain(path: &Path, text: &str, e: ParseError) -> Error {
    // toml's span of the document as a whole (a missing top-level key) is `0..0`.
    let span = match &e {
        ParseError::Toml(e) => e.span().filter(|s| *s != (0..0)),
        _ => None,
    };
    let offset = span.as_ref().map(|s| s.start);
    let at = match &e {
        ParseError::Toml(_) => offset.map(|o| line_column(text.as_bytes(), o)),
        ParseError::Json(e, _) => (e.line() > 0).then(|| (e.line(), e.column())),
        ParseError::Overrides(..) => None,
    }
    .map(|(line, column)| format!("line {line}, column {column}"));
    // One paragraph: the parser's message may span lines.
    let mut message = e
        .message()
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join("; ");
    // toml says nothing, or what it expected instead, of a control character there.
    let control = |o: usize| {
        (text.get(o..).and_then(|r| r.chars().next()))
            .is_some_and(|c| c.is_control() && !matches!(c, '\t' | '\n'))
    };
    if let Some(o) = offset.filter(|&o| message.is_empty() || control(o)) {
        message = found_at(text, o);
    }
    let message = plain(&message);
    // After the overrides, toml names the key, but without indices (`light.position`).
    let set = match &e {
        ParseError::Overrides(e, overrides) => {
            let full = e.to_string();
            let key = full
                .lines()
                .find_map(|l| l.strip_prefix("in `")?.strip_suffix('`'))
                .unwrap_or("")
                .to_string();
            Some((key, *overrides))
        }
        _ => None,
    };
    if let Some(unknown) = Unknown::parse(&message) {
        let place = match &set {
            None => Place::File {
                at: at.as_deref(),
                arrays: offset.map(|o| array_counts(text, o)).unwrap_or_default(),
            },
            Some((key, overrides)) => {
                let key = match (unknown.field, key.is_empty()) {
                    (true, false) => format!("{key}.{}", unknown.name),
                    (true, true) => unknown.name.clone(),
                    (false, _) => key.clone(),
                };
                Place::Overrides(set_key(&key, overrides))
            }
        };
        if let Some(e) = unknown.error(path, place) {
            return e;
        }
    }
    if let Some((key, overrides)) = set {
        let message = names_instead(&key, message);
        return match set_key(&key, overrides) {
            Some(key) => Error::Invalid {
                path: path.to_path_buf(),
                key,
                message,
            },
            None if key.is_empty() => Error::Syntax {
                path: path.to_path_buf(),
                message: format!("after the overrides: {message}"),
            },
            None => Error::Syntax {
                path: path.to_path_buf(),
                message: format!("after the overrides: {key}: {message}"),
            },
        };
    }
    // An empty span is a place between two characters, not a value with a key.
    let key = match &e {
        ParseError::Json(_, key) => (!key.is_empty() && key != ".").then(|| key.clone()),
        _ => span
            .filter(|s| !s.is_empty())
            .and_then(|s| key_at(text, s.start)),
    };
    let message = match &key {
        Some(key) => names_instead(key, message),
        None => message,
    };
    let message = match (at, key) {
        (Some(at), Some(key)) => format!("{at}: {key}: {message}"),
        (Some(at), None) => {
            let within = offset
                .and_then(|o| header_at(text, o))
                .map(|h| format!(" (in {h})"))
                .unwrap_or_default();
            format!("{at}{within}: {message}")
        }
        (None, _) => message,
    };
    Error::Syntax {
        path: path.to_path_buf(),
        message,
    }
}

/// `message` with serde's words for Rust types (`expected struct ImageFile`, `expected
/// i64`, `expected a sequence`) in the words of a scene file.
fn plain(message: &str) -> String {
    let mut out = String::with_capacity(message.len());
    let mut rest = message;
    while let Some(i) = rest.find("expected ") {
        out.push_str(&rest[..i]);
        let after = &rest[i + "expected ".len()..];
        let word_end = |s: &str| {
            s.find(|c: char| !c.is_alphanumeric() && c != '_')
                .unwrap_or(s.len())
        };
        let (said, len) = if let Some(name) = after.strip_prefix("struct ") {
            ("a table", "struct ".len() + word_end(name))
        } else if after.starts_with("a sequence") {
            ("an array", "a sequence".len())
        } else if after.starts_with("string only") {
            ("a name (a string)", "string only".len())
        } else {
            match &after[..word_end(after)] {
                w @ ("i64" | "i32" | "u64" | "u32" | "usize") => ("an integer", w.len()),
                w @ ("f64" | "f32") => ("a number", w.len()),
                _ => ("", 0),
            }
        };
        out.push_str("expected ");
        if said.is_empty() {
            rest = after;
        } else {
            out.push_str(said);
            rest = &after[len..];
        }
    }
    out.push_str(rest);
    out
}

/// What is wrong at byte `offset` of `text`, for a TOML error that came without a message:
/// the character there.
fn found_at(text: &str, offset: usize) -> String {
    let Some(rest) = text.get(offset..) else {
        return "not valid TOML".into();
    };
    match rest.chars().next() {
        None => "unexpected end of the file".into(),
        Some('\r') => "a bare carriage return: lines must end with \\n or \\r\\n".into(),
        Some(c) if c.is_control() && c != '\t' => format!(
            "a control character (U+{:04X}) is not allowed in TOML",
            u32::from(c)
        ),
        Some(c) => format!("unexpected `{c}`"),
    }
}

/// The key an error after the overrides is at (`light.bogus`, as toml names it, without
/// indices) as the last override that set it names it: `--set light.1.bogus`, or `--set
/// light.1 (light.bogus)` when it set a whole table.
fn set_key(key: &str, overrides: &Overrides) -> Option<String> {
    let segments: Vec<&str> = key.split('.').collect();
    overrides.iter().rev().find_map(|(set, _)| {
        let named: Vec<&str> = set
            .split('.')
            .filter(|s| s.parse::<usize>().is_err())
            .collect();
        if named == segments {
            Some(format!("--set {set}"))
        } else if segments.starts_with(&named) {
            Some(format!("--set {set} ({key})"))
        } else {
            None
        }
    })
}

/// The key (`light[0].position`) of the innermost value or table header of the TOML `text`
/// that holds byte `offset`.
fn key_at(text: &str, offset: usize) -> Option<String> {
    let doc = toml_edit::ImDocument::parse(text).ok()?;
    key_in(doc.as_table(), offset)
}

/// [`key_at`] within `table`.
fn key_in(table: &dyn TableLike, offset: usize) -> Option<String> {
    let holds = |span: Option<std::ops::Range<usize>>| span.is_some_and(|s| s.contains(&offset));
    table.iter().find_map(|(name, item)| match item {
        Item::ArrayOfTables(tables) => tables
            .iter()
            .enumerate()
            .find_map(|(i, t)| under(format!("{name}[{i}]"), t, holds(t.span()), offset)),
        Item::Table(t) => under(name.to_string(), t, holds(t.span()), offset),
        Item::Value(Value::InlineTable(t)) => under(name.to_string(), t, holds(t.span()), offset),
        Item::Value(Value::Array(a)) => a
            .iter()
            .enumerate()
            .find_map(|(i, v)| match v {
                Value::InlineTable(t) => under(format!("{name}[{i}]"), t, holds(t.span()), offset),
                _ => None,
            })
            .or_else(|| holds(a.span()).then(|| name.to_string())),
        Item::Value(v) => holds(v.span()).then(|| name.to_string()),
        Item::None => None,
    })
}

/// The key under the table at `key` that holds `offset`, else `key` if the table itself
/// does (`here`).
fn under(key: String, table: &dyn TableLike, here: bool, offset: usize) -> Option<String> {
    match key_in(table, offset) {
        Some(inner) => Some(format!("{key}.{inner}")),
        None => here.then_some(key),
    }
}

/// Where a parse error is.
enum Place<'a> {
    /// In the file: the line and column where known, and how many `[[...]]` headers of
    /// each name precede it.
    File {
        at: Option<&'a str>,
        arrays: Vec<(String, usize)>,
    },
    /// After the overrides, in the key of the one that set it ([`set_key`]) if one did.
    Overrides(Option<String>),
}

/// serde's "unknown field `x`, expected one of `a`, `b`" (or "unknown variant").
struct Unknown {
    field: bool,
    name: String,
    expected: Vec<String>,
}

impl Unknown {
    fn parse(message: &str) -> Option<Unknown> {
        let (field, rest) = if let Some(r) = message.strip_prefix("unknown field `") {
            (true, r)
        } else {
            (false, message.strip_prefix("unknown variant `")?)
        };
        let end = rest.find("`, ")?;
        // toml adds the key path on a line of its own ("; in `light`" once joined).
        let list = &rest[end + 3..];
        let list = list.find("; in `").map_or(list, |i| &list[..i]);
        let expected = list
            .split('`')
            .skip(1)
            .step_by(2)
            .map(str::to_string)
            .collect();
        Some(Unknown {
            field,
            name: rest[..end].to_string(),
            expected,
        })
    }

    /// The error naming the table, the key meant and the keys there are; `None` when
    /// the list of keys is not one of the scene's tables.
    fn error(&self, path: &Path, place: Place) -> Option<Error> {
        let table = catalogue().iter().find(|t| t.names == self.expected)?;
        let (arrays, place, set) = match place {
            Place::File { at, arrays } => (
                arrays,
                at.map(|a| format!("{a}; ")).unwrap_or_default(),
                None,
            ),
            Place::Overrides(None) => (Vec::new(), "after the overrides; ".into(), None),
            Place::Overrides(Some(set)) => (Vec::new(), String::new(), Some(set)),
        };
        let prefix = table.key_prefix(&arrays);
        let list = self.expected.join(", ");
        let suggestion = closest(&self.name, &self.expected)
            .map(|s| format!("; did you mean `{s}`?"))
            .unwrap_or_default();
        let (key, message) = if self.field {
            let key = if prefix.is_empty() {
                self.name.clone()
            } else {
                format!("{prefix}.{}", self.name)
            };
            let within = if prefix.is_empty() {
                "at the top level".to_string()
            } else {
                format!("in {}", table.shown)
            };
            let message = format!(
                "unknown key {within}{suggestion} ({place}{} takes {list})",
                table.shown
            );
            (key, message)
        } else {
            let key = format!("{prefix}.{}", table.field);
            let message = format!(
                "unknown value `{}`{suggestion} ({place}expected one of {list})",
                self.name
            );
            (key, message)
        };
        Some(Error::Invalid {
            path: path.to_path_buf(),
            key: set.unwrap_or(key),
            message,
        })
    }
}

/// A table of the scene file (its keys), or a key with a fixed set of values.
struct Entry {
    /// Key path of the table: `image`, `light`, `material.back`, `` for the top level.
    table: &'static str,
    /// Whether `table`'s first segment is an array of tables (`[[light]]`).
    array: bool,
    /// For a set of values, the key that takes them (`type`); empty for a table.
    field: &'static str,
    /// How the table is named in a message.
    shown: &'static str,
    /// The keys of the table, or the values of the key.
    names: Vec<String>,
}

impl Entry {
    /// The key path of the table, indexed (`light[2]`) where the index is known from
    /// the `[[...]]` headers before the error.
    fn key_prefix(&self, arrays: &[(String, usize)]) -> String {
        let (head, tail) = self.table.split_once('.').unwrap_or((self.table, ""));
        let mut prefix = head.to_string();
        if self.array {
            if let Some((_, n)) = arrays.iter().find(|(name, _)| name == head) {
                prefix = format!("{head}[{}]", n - 1);
            }
        }
        if !tail.is_empty() {
            prefix = format!("{prefix}.{tail}");
        }
        prefix
    }
}

/// How many `[[name]]` headers precede byte `offset` of `text`, by name.
fn array_counts(text: &str, offset: usize) -> Vec<(String, usize)> {
    let mut counts: Vec<(String, usize)> = Vec::new();
    let before = text.get(..offset).unwrap_or(text);
    for line in before.lines() {
        let line = line.split('#').next().unwrap_or("").trim();
        let Some(name) = line.strip_prefix("[[").and_then(|l| l.strip_suffix("]]")) else {
            continue;
        };
        let name = name.trim().trim_matches('"');
        match counts.iter_mut().find(|(n, _)| n == name) {
            Some((_, c)) => *c += 1,
            None => counts.push((name.to_string(), 1)),
        }
    }
    counts
}

/// The table header (`[camera]`, `[[light]]` with its number) that byte `offset` of
/// `text` is under, if any.
fn header_at(text: &str, offset: usize) -> Option<String> {
    // The line holding `offset` counts: a missing key is reported at the header.
    let end = text
        .get(offset..)
        .and_then(|rest| rest.find('\n'))
        .map_or(text.len(), |i| offset + i);
    let mut header = None;
    let mut counts: Vec<(String, usize)> = Vec::new();
    for line in text.get(..end).unwrap_or(text).lines() {
        let line = line.split('#').next().unwrap_or("").trim();
        if let Some(name) = line.strip_prefix("[[").and_then(|l| l.strip_suffix("]]")) {
            let name = name.trim().to_string();
            let n = match counts.iter_mut().find(|(n, _)| *n == name) {
                Some((_, c)) => {
                    *c += 1;
                    *c
                }
                None => {
                    counts.push((name.clone(), 1));
                    1
                }
            };
            header = Some(format!("[[{name}]] number {n}"));
        } else if let Some(name) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            header = Some(format!("[{}]", name.trim()));
        }
    }
    header
}

/// `message`, or where `key` takes a fixed set of names and the parser said only that it
/// got something else (toml "wanted string or table", or after an override "invalid type:
/// unit variant"; serde_json "expected value"), which names it takes.
fn names_instead(key: &str, message: String) -> String {
    let vague = ["wanted string or table", "expected value"].contains(&&*message)
        || message.contains("unit variant");
    match value_names(key) {
        Some(names) if vague => format!("expected one of {}", names.join(", ")),
        _ => message,
    }
}

/// A validation error `e` at a key an override set (the key itself, a table holding it or
/// a key within it) names the override too: `sphere[0].radius (--set sphere.0.radius)`.
pub fn name_override(e: Error, overrides: &Overrides) -> Error {
    let Error::Invalid { path, key, message } = e else {
        return e;
    };
    // `sphere.0.radius` as the validator writes it: `sphere[0].radius`.
    let written = |k: &str| {
        k.split('.').fold(String::new(), |mut w, part| {
            if part.parse::<usize>().is_ok() && !w.is_empty() {
                w.push_str(&format!("[{part}]"));
            } else {
                if !w.is_empty() {
                    w.push('.');
                }
                w.push_str(part);
            }
            w
        })
    };
    let within = |inner: &str, outer: &str| {
        inner == outer
            || inner
                .strip_prefix(outer)
                .is_some_and(|rest| rest.starts_with(['.', '[']))
    };
    let set = overrides.iter().rev().find(|(k, _)| {
        let k = written(k);
        within(&key, &k) || within(&k, &key)
    });
    let key = match set {
        Some((k, _)) => format!("{key} (--set {k})"),
        None => key,
    };
    Error::Invalid { path, key, message }
}

/// The names a key of a fixed set of values takes (`light[0].type`: directional, point,
/// spot), if it is one.
fn value_names(key: &str) -> Option<&'static [String]> {
    let mut bare = String::new();
    let mut inside = false;
    for c in key.chars() {
        match c {
            '[' => inside = true,
            ']' => inside = false,
            c if !inside => bare.push(c),
            _ => {}
        }
    }
    let (table, field) = bare.rsplit_once('.')?;
    (catalogue().iter())
        .find(|e| !e.field.is_empty() && e.table == table && e.field == field)
        .map(|e| &e.names[..])
}

/// The scene's tables and value sets, with their names as serde lists them.
fn catalogue() -> &'static [Entry] {
    static CATALOGUE: OnceLock<Vec<Entry>> = OnceLock::new();
    CATALOGUE.get_or_init(|| {
        let table = |table, array, shown, names| Entry {
            table,
            array,
            field: "",
            shown,
            names,
        };
        let values = |table, array, field, names| Entry {
            table,
            array,
            field,
            shown: "",
            names,
        };
        vec![
            table("", false, "the top level", keys::<file::SceneFile>()),
            table("image", false, "[image]", keys::<file::ImageFile>()),
            table("output", false, "[output]", keys::<file::OutputFile>()),
            table("camera", false, "[camera]", keys::<file::CameraFile>()),
            table("shading", false, "[shading]", keys::<file::ShadingFile>()),
            table("light", true, "[[light]]", keys::<file::LightFile>()),
            table(
                "material",
                true,
                "[[material]]",
                keys::<file::MaterialFile>(),
            ),
            table(
                "material.back",
                true,
                "a material's back",
                keys::<file::MaterialKeys>(),
            ),
            table("mesh", true, "[[mesh]]", keys::<file::MeshFile>()),
            table("sphere", true, "[[sphere]]", keys::<file::SphereFile>()),
            table(
                "depth_cue",
                false,
                "[depth_cue]",
                keys::<file::DepthCueFile>(),
            ),
            table(
                "depth_shading",
                false,
                "[depth_shading]",
                keys::<file::DepthShadingFile>(),
            ),
            values(
                "camera",
                false,
                "type",
                variants::<crate::camera::Projection>(),
            ),
            values("light", true, "type", variants::<file::LightType>()),
            values("shading", false, "mode", variants::<crate::Mode>()),
            values(
                "shading",
                false,
                "model",
                variants::<crate::shade::SpecularModel>(),
            ),
            values(
                "output",
                false,
                "tonemap",
                variants::<crate::output::Tonemap>(),
            ),
            values("mesh", true, "normals", variants::<file::Normals>()),
            values(
                "depth_cue",
                false,
                "mode",
                variants::<crate::modes::FogMode>(),
            ),
            values(
                "depth_cue",
                false,
                "distance",
                variants::<crate::modes::FogDistance>(),
            ),
            values(
                "depth_shading",
                false,
                "quantity",
                variants::<crate::modes::DepthQuantity>(),
            ),
            values(
                "depth_shading",
                false,
                "colormap",
                variants::<crate::modes::Colormap>(),
            ),
        ]
    })
}

const NO_SUCH_NAME: &str = "raylit: no such name";

/// The keys of table `T`, from serde's own message for an unknown key.
fn keys<T: DeserializeOwned>() -> Vec<String> {
    let text = format!("\"{NO_SUCH_NAME}\" = 0");
    match toml::from_str::<T>(&text) {
        Err(e) => Unknown::parse(e.message()).map_or_else(Vec::new, |u| u.expected),
        Ok(_) => Vec::new(),
    }
}

/// The values of enum `T`, from serde's own message for an unknown value.
fn variants<T: DeserializeOwned>() -> Vec<String> {
    #[derive(Deserialize)]
    struct Holder<T> {
        #[allow(dead_code)]
        v: T,
    }
    let text = format!("v = \"{NO_SUCH_NAME}\"");
    match toml::from_str::<Holder<T>>(&text) {
        Err(e) => Unknown::parse(e.message()).map_or_else(Vec::new, |u| u.expected),
        Ok(_) => Vec::new(),
    }
}

/// The candidate closest to `name`, if it is close enough to be a typo of it.
pub fn closest<'a>(name: &str, candidates: &'a [impl AsRef<str>]) -> Option<&'a str> {
    let name = name.to_lowercase();
    let limit = match name.chars().count() {
        0..=3 => 1,
        4..=8 => 2,
        _ => 3,
    };
    let typo = candidates
        .iter()
        .map(|c| (distance(&name, &c.as_ref().to_lowercase()), c.as_ref()))
        .filter(|&(d, _)| d <= limit)
        .min_by_key(|&(d, _)| d)
        .map(|(_, c)| c);
    // Or a name cut short: `ortho` for `orthographic`.
    typo.or_else(|| {
        let mut prefixed = candidates
            .iter()
            .map(AsRef::as_ref)
            .filter(|c| name.chars().count() >= 3 && c.to_lowercase().starts_with(&name));
        match (prefixed.next(), prefixed.next()) {
            (Some(c), None) => Some(c),
            _ => None,
        }
    })
}

/// Edit distance with adjacent transpositions (optimal string alignment): insertions,
/// deletions, substitutions and swaps of neighbours each count 1.
pub fn distance(a: &str, b: &str) -> usize {
    let (a, b): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
    // Rows i-2, i-1 and i of the table.
    let mut before: Vec<usize> = vec![0; b.len() + 1];
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut row = vec![0; b.len() + 1];
    for i in 1..=a.len() {
        row[0] = i;
        for j in 1..=b.len() {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            let mut d = (prev[j] + 1).min(row[j - 1] + 1).min(prev[j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                d = d.min(before[j - 2] + 1);
            }
            row[j] = d;
        }
        std::mem::swap(&mut before, &mut prev);
        std::mem::swap(&mut prev, &mut row);
    }
    prev[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn serde_type_words_read_as_scene_words() {
        assert_eq!(
            plain("invalid type: integer `5`, expected struct ImageFile"),
            "invalid type: integer `5`, expected a table"
        );
        assert_eq!(
            plain("expected i64; expected f64"),
            "expected an integer; expected a number"
        );
        assert_eq!(plain("expected a sequence"), "expected an array");
        // Words of the scene's own already: left as they are.
        let own = "invalid length 4, expected an array of 3 numbers; expected one of `a`, `b`";
        assert_eq!(plain(own), own);
        assert_eq!(plain("expected "), "expected ");
    }

    #[test]
    fn every_table_and_value_set_is_listed() {
        for e in catalogue() {
            assert!(e.names.len() >= 2, "{} {}: {:?}", e.table, e.field, e.names);
        }
    }

    #[test]
    fn edit_distance() {
        assert_eq!(distance("widht", "width"), 1);
        assert_eq!(distance("radious", "radius"), 1);
        assert_eq!(distance("", "abc"), 3);
        assert_eq!(distance("kitten", "sitting"), 3);
        assert_eq!(closest("Widht", &["width", "height"]), Some("width"));
        assert_eq!(closest("colour", &["color", "mode"]), Some("color"));
        assert_eq!(closest("zzzzzz", &["width", "height"]), None);
        assert_eq!(
            closest("ortho", &["perspective", "orthographic"]),
            Some("orthographic")
        );
    }

    #[test]
    fn key_at_names_the_innermost_key() {
        let text = "[image]\nwidth = 8\n[[light]]\ntype = \"point\"\n[[light]]\n\
                    position = [1, 2]\nback = { diffuse = [1] }\n";
        let at = |offset: usize| key_at(text, offset);
        assert_eq!(at(text.find('8').unwrap()).as_deref(), Some("image.width"));
        assert_eq!(
            at(text.find("[1, 2]").unwrap() + 1).as_deref(),
            Some("light[1].position")
        );
        assert_eq!(
            at(text.find("[1]").unwrap()).as_deref(),
            Some("light[1].back.diffuse")
        );
        assert_eq!(
            at(text.rfind("[[light]]").unwrap()).as_deref(),
            Some("light[1]")
        );
        assert_eq!(at(0).as_deref(), Some("image"));
        assert_eq!(key_at("a = = 1", 4), None);
    }

    #[test]
    fn set_key_names_the_override() {
        let one = |key: &str| [(key.to_string(), "1".to_string())];
        assert_eq!(
            set_key("light.bogus", &one("light.1.bogus")).as_deref(),
            Some("--set light.1.bogus")
        );
        assert_eq!(
            set_key("light.bogus", &one("light.1")).as_deref(),
            Some("--set light.1 (light.bogus)")
        );
        assert_eq!(set_key("light.bogus", &one("image.width")), None);
    }

    #[test]
    fn found_at_names_the_character() {
        assert_eq!(
            found_at("a\rb", 1),
            "a bare carriage return: lines must end with \\n or \\r\\n"
        );
        assert_eq!(
            found_at("#\u{7f}", 1),
            "a control character (U+007F) is not allowed in TOML"
        );
        assert_eq!(found_at("x", 1), "unexpected end of the file");
        assert_eq!(found_at("=", 0), "unexpected `=`");
    }

    #[test]
    fn sizes() {
        assert_eq!(super::super::memory::parse_size("64K"), Some(64 << 10));
        assert_eq!(super::super::memory::parse_size("2GiB"), Some(2 << 30));
        assert_eq!(super::super::memory::parse_size("12"), Some(12));
        assert_eq!(super::super::memory::parse_size("x"), None);
        assert_eq!(super::super::memory::parse_size("1.5G"), None);
        assert_eq!(super::super::memory::parse_size("-1"), None);
        assert_eq!(
            super::super::memory::parse_size("99999999T"),
            Some(u64::MAX)
        );
    }
}
