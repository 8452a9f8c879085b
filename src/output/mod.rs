//! Writing the film: linear EXR with all layers, tone-mapped sRGB PNG. Every file is
//! written to a temporary name in its folder and renamed, so a failure never leaves a
//! partial file and never touches an existing one.

mod exr;
pub(crate) mod png;

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::error::{Error, Result};
use crate::film::Film;

pub use png::{encode_srgb, tonemap};

/// How PNG output maps linear values to `[0, 1]` (after exposure).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Tonemap {
    /// `min(x, 1)`.
    #[default]
    Clamp,
    /// `x / (1 + x)`.
    Reinhard,
    /// Narkowicz's ACES filmic fit, clamped.
    Aces,
}

/// The file formats, by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// `.exr`.
    Exr,
    /// `.png`.
    Png,
}

impl Format {
    /// The format of `path` from its extension (case-insensitive).
    pub fn of(path: &Path) -> Result<Format> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("exr") => Ok(Format::Exr),
            Some("png") => Ok(Format::Png),
            _ => Err(Error::Output {
                path: path.to_path_buf(),
                message: "unknown output format: the extension must be .exr or .png".into(),
            }),
        }
    }
}

/// The PNG of `film` (`exposure` in stops, then `tonemap`, then sRGB), as [`write_all`]
/// writes it.
pub fn png_bytes(film: &Film, tonemap: Tonemap, exposure: f64) -> Result<Vec<u8>, String> {
    png::encode(film, tonemap, exposure)
}

/// One channel of an EXR of chosen channels ([`exr_bytes`]).
#[derive(Clone, Debug)]
pub enum Channel {
    /// 32-bit floats.
    F32(Vec<f32>),
    /// 32-bit unsigned integers (EXR's `UINT`).
    U32(Vec<u32>),
}

/// An EXR of `width` x `height` pixels holding `channels` (name, samples row-major from
/// the top), compressed losslessly as [`write_all`]'s.
pub fn exr_bytes(
    width: u32,
    height: u32,
    channels: Vec<(&str, Channel)>,
) -> Result<Vec<u8>, String> {
    let channels = (channels.into_iter())
        .map(|(name, c)| {
            let samples = match c {
                Channel::F32(v) => ::exr::prelude::FlatSamples::F32(v),
                Channel::U32(v) => ::exr::prelude::FlatSamples::U32(v),
            };
            ::exr::prelude::AnyChannel::new(name, samples)
        })
        .collect();
    exr::encode_channels(width, height, channels)
}

/// Checks, before rendering, that `path` can be written: a known extension and an
/// existing, writable folder.
pub fn check_writable(path: &Path) -> Result<()> {
    Format::of(path)?;
    let dir = folder(path);
    let err = |message: String| Error::Output {
        path: path.to_path_buf(),
        message,
    };
    if !dir.is_dir() {
        return Err(err(format!("the folder {} does not exist", dir.display())));
    }
    let probe = temp_name(path);
    std::fs::File::create(&probe)
        .map_err(|e| err(format!("cannot write in {}: {e}", dir.display())))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// Where `path` is on the disk: its folder made absolute with links resolved, then its
/// name (the file need not exist); `path` itself where the folder cannot be resolved.
fn resolved(path: &Path) -> PathBuf {
    match (std::fs::canonicalize(folder(path)), path.file_name()) {
        (Ok(dir), Some(name)) => dir.join(name),
        _ => path.to_path_buf(),
    }
}

/// Whether `a` and `b` name the same file (`./out.png` and `out.png`, a link to it).
#[must_use]
pub fn same_file(a: &Path, b: &Path) -> bool {
    resolved(a) == resolved(b)
}

/// Writes `film` to each of `paths` in the format its extension names (PNG with
/// `exposure`, stops, and `tonemap`), all or none: every file is written and synced beside
/// its path first, and only then are they renamed into place, so a failure (a full disk
/// at the second file) leaves every existing output as it was. A file named twice (also
/// as `./out.png` and `out.png`) is written once.
pub fn write_all(film: &Film, paths: &[PathBuf], tonemap: Tonemap, exposure: f64) -> Result<()> {
    let mut written: Vec<(&Path, PathBuf)> = Vec::with_capacity(paths.len());
    let result = (|| {
        for (k, path) in paths.iter().enumerate() {
            if paths[..k].iter().any(|p| same_file(p, path)) {
                continue;
            }
            let bytes = match Format::of(path)? {
                Format::Exr => exr::encode(film),
                Format::Png => png::encode(film, tonemap, exposure),
            }
            .map_err(|message| Error::Output {
                path: path.clone(),
                message,
            })?;
            let tmp = temp_name(path);
            // Listed before it is written, so a half-written one is removed too.
            written.push((path, tmp.clone()));
            write_synced(&tmp, &bytes).map_err(|reason| Error::Io {
                path: path.clone(),
                reason,
            })?;
        }
        for (path, tmp) in &written {
            std::fs::rename(tmp, path).map_err(|reason| Error::Io {
                path: path.to_path_buf(),
                reason,
            })?;
        }
        Ok(())
    })();
    if result.is_err() {
        for (_, tmp) in &written {
            let _ = std::fs::remove_file(tmp);
        }
    }
    result
}

fn folder(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

fn temp_name(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map_or_else(Default::default, |n| n.to_os_string());
    let mut tmp = std::ffi::OsString::from(".");
    tmp.push(name);
    tmp.push(format!(".raylit-{}.tmp", std::process::id()));
    folder(path).join(tmp)
}

/// Writes `bytes` to a temporary file beside `path`, syncs it, and renames it to `path`.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = temp_name(path);
    let io = |reason| Error::Io {
        path: path.to_path_buf(),
        reason,
    };
    let result = write_synced(&tmp, bytes).and_then(|()| std::fs::rename(&tmp, path));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(io)
}

/// Creates `path` holding `bytes`, synced to the disk.
fn write_synced(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut f = std::fs::File::create(path)?;
    f.write_all(bytes)?;
    f.sync_all()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A failure at the second of two outputs (its folder does not exist) leaves the first,
    /// already encoded and written beside its path, unrenamed: the existing file keeps its
    /// bytes and no temporary file is left.
    #[test]
    fn outputs_are_written_all_or_none() {
        let dir = tempfile::tempdir().unwrap();
        let first = dir.path().join("a.png");
        std::fs::write(&first, b"before").unwrap();
        let second = dir.path().join("missing").join("b.exr");
        let film = Film::new(4, 2, true);
        let written = write_all(&film, &[first.clone(), second], Tonemap::Clamp, 0.0);
        assert!(written.is_err());
        assert_eq!(std::fs::read(&first).unwrap(), b"before");
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["a.png"]);
        // Both in a folder that exists: both written, the same file named twice (the
        // second time through `sub/..`) once.
        let second = dir.path().join("b.exr");
        std::fs::create_dir(dir.path().join("sub")).unwrap();
        let again = dir.path().join("sub").join("..").join("a.png");
        assert!(same_file(&first, &again) && !same_file(&first, &second));
        write_all(
            &film,
            &[first.clone(), second.clone(), again],
            Tonemap::Clamp,
            0.0,
        )
        .unwrap();
        assert_eq!(&std::fs::read(&first).unwrap()[..4], b"\x89PNG");
        assert!(std::fs::metadata(&second).unwrap().len() > 0);
    }
}
