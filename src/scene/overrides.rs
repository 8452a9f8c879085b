//! `--set` overrides: changes to the scene file, applied to its parsed value before
//! validation.

use std::path::Path;

use crate::error::{Error, Result};

/// Changes to the scene file applied before validation: `(key path, value)` pairs such
/// as `("light.0.cutoff", "20")` or `("image.width", "64")`. A numeric segment indexes an
/// array of tables; a value is read as TOML (`20`, `[1, 0, 0]`, `true`), else as a string.
pub type Overrides = [(String, String)];

/// Applies `overrides` in order to `root`, the scene file as parsed; an error names the
/// file `path` and the override.
pub(super) fn apply(root: &mut toml::Value, overrides: &Overrides, path: &Path) -> Result<()> {
    for (key, raw) in overrides {
        set(root, key, raw).map_err(|message| Error::Invalid {
            path: path.to_path_buf(),
            key: format!("--set {key}"),
            message,
        })?;
    }
    Ok(())
}

/// Sets `key` (dotted path; numbers index arrays) in `root` to `raw` read as one TOML value,
/// else as a string.
fn set(root: &mut toml::Value, key: &str, raw: &str) -> std::result::Result<(), String> {
    let value = match toml::from_str::<toml::Table>(&format!("v = {raw}")) {
        Ok(mut t) => match (t.remove("v"), t.is_empty()) {
            (Some(v), true) => v,
            _ => {
                return Err(format!(
                    "the value must be one TOML value (`20`, `[1, 0, 0]`, `\"text\"`), but \
                     {raw:?} holds more after it"
                ))
            }
        },
        Err(_) => toml::Value::String(raw.to_string()),
    };
    let segments: Vec<&str> = key.split('.').collect();
    let mut here = root;
    for (i, seg) in segments.iter().enumerate() {
        let last = i + 1 == segments.len();
        here = match here {
            toml::Value::Table(t) => {
                if last {
                    t.insert(seg.to_string(), value);
                    return Ok(());
                }
                t.entry(seg.to_string())
                    .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            }
            toml::Value::Array(a) => {
                let n = a.len();
                let k: usize = seg
                    .parse()
                    .map_err(|_| format!("\"{seg}\" is not an index into an array"))?;
                let slot = a
                    .get_mut(k)
                    .ok_or_else(|| format!("index {k} is out of range: there are {n}"))?;
                if last {
                    *slot = value;
                    return Ok(());
                }
                slot
            }
            _ => return Err(format!("\"{}\" is not a table", segments[..i].join("."))),
        };
    }
    Err("empty key".into())
}
