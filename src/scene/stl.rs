//! STL meshes (ASCII and binary), read by stl_io: every facet, one material (the mesh's or
//! the default), flat-shaded with `normals = "auto"` (the facet normals are flat normals).

use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::Path;

use stl_io::TriangleIterator;

use super::mesh::{reserve, scene_bytes, MeshArrays, MeshLoad};
use super::meshfile::{Placement, Summary};
use super::{default_material, MemoryBudget, Normals, Scene};

/// Bytes of a binary STL before its facets: an 80-byte header and the facet count.
const BINARY_HEADER: u64 = 84;

/// Bytes of one binary STL facet: normal, three corners (f32) and a 16-bit attribute.
const BINARY_FACET: u64 = 50;

/// Fewest bytes an ASCII facet takes (`facet normal`, `outer loop`, three `vertex`
/// lines, `endloop`, `endfacet`, one-digit numbers), for the memory estimate.
const MIN_ASCII_FACET: u64 = 80;

/// Appends the facets of the STL file at `path` to `scene`.
pub(super) fn load(
    scene: &mut Scene,
    path: &Path,
    placement: Placement,
    budget: &MemoryBudget,
) -> Result<Summary, String> {
    let mut file = File::open(path).map_err(|e| e.to_string())?;
    let len = file.metadata().map_err(|e| e.to_string())?.len();
    let mut start = [0u8; 84];
    let got = read_up_to(&mut file, &mut start).map_err(|e| e.to_string())?;
    let ascii = start[..got].trim_ascii_start().starts_with(b"solid");
    let declared =
        (got == 84).then(|| u32::from_le_bytes([start[80], start[81], start[82], start[83]]));
    let binary = declared.is_some_and(|n| len == BINARY_HEADER + BINARY_FACET * n as u64);
    let facets = match declared {
        Some(n) if binary => n as u64,
        _ if ascii => len / MIN_ASCII_FACET,
        Some(n) => {
            return Err(format!(
                "not a valid binary STL: its header says {n} facets, which take {} bytes, \
                 but the file has {len} (and it does not start with `solid`, as an ASCII STL \
                 does)",
                BINARY_HEADER + BINARY_FACET * n as u64
            ))
        }
        None => {
            return Err(format!(
                "not a valid STL file: {len} bytes, fewer than a binary STL's 84-byte header, \
                 and it does not start with `solid`, as an ASCII STL does"
            ))
        }
    };
    // stl_io's own index (a vertex hash map) and triangles, then raylit's copy.
    reserve(
        budget,
        3 * 60 * facets + 28 * facets + scene_bytes(3 * facets, facets),
    )?;
    file.seek(SeekFrom::Start(0)).map_err(|e| e.to_string())?;
    let mesh = if binary {
        // stl_io takes any file starting with `solid ` for ASCII, which many binary STLs'
        // headers do; the header says nothing else, so it is handed over blanked.
        let mut blanked = BlankHeader {
            inner: file,
            pos: 0,
        };
        let triangles = stl_io::create_stl_reader(&mut blanked).map_err(|e| e.to_string())?;
        indexed(triangles, "facet")?
    } else {
        let mut reader = BufReader::new(file);
        let triangles = stl_io::create_stl_reader(&mut reader)
            .map_err(|e| format!("not a valid ASCII STL: {e}"))?;
        indexed(triangles, "ASCII facet")?
    };
    let positions: Vec<f32> = mesh.vertices.iter().flat_map(|v| v.0).collect();
    let indices: Vec<u32> = (mesh.faces.iter())
        .flat_map(|f| f.vertices.map(|i| i as u32))
        .collect();
    let material = match placement.material {
        Some(m) => m,
        None => default_material(&mut scene.materials),
    };
    let normals = match placement.normals {
        Normals::Auto => Normals::Flat,
        n => n,
    };
    let mut load = MeshLoad::start(scene);
    load.add(
        scene,
        &MeshArrays::new(&positions, &indices),
        placement.transform,
        normals,
        material,
    )?;
    load.finish(scene, path);
    Ok(Summary {
        objects: vec![if binary { "binary STL" } else { "ASCII STL" }.to_string()],
        geometry_faces: Vec::new(),
        materials: Vec::new(),
        lights: 0,
    })
}

/// stl_io's indexed mesh of `triangles` (equal corners merged); an error names the facet
/// (`what` and its number, from 1) where reading stopped.
fn indexed(
    mut triangles: Box<dyn TriangleIterator<Item = std::io::Result<stl_io::Triangle>> + '_>,
    what: &str,
) -> Result<stl_io::IndexedMesh, String> {
    // stl_io's errors say what was wrong, not where: count the facets read until it stops.
    let mut read = 0u64;
    let mut failed = None;
    let counted = std::iter::from_fn(|| match triangles.next()? {
        Ok(t) => {
            read += 1;
            Some(Ok(t))
        }
        Err(e) => {
            failed = Some(e.to_string());
            None
        }
    });
    let mesh = Counted(counted)
        .as_indexed_triangles()
        .map_err(|e| e.to_string())?;
    match failed {
        Some(e) => Err(format!("{what} {}: {e}", read + 1)),
        None => Ok(mesh),
    }
}

/// An iterator of triangles as stl_io's `TriangleIterator`.
struct Counted<I>(I);

impl<I: Iterator<Item = std::io::Result<stl_io::Triangle>>> Iterator for Counted<I> {
    type Item = std::io::Result<stl_io::Triangle>;
    fn next(&mut self) -> Option<Self::Item> {
        self.0.next()
    }
}

impl<I: Iterator<Item = std::io::Result<stl_io::Triangle>>> TriangleIterator for Counted<I> {}

/// A binary STL with its 80-byte header read as zeros (so stl_io does not take it for
/// ASCII); seeks only to the start.
struct BlankHeader<R> {
    inner: R,
    pos: u64,
}

impl<R: Read + Seek> Read for BlankHeader<R> {
    fn read(&mut self, out: &mut [u8]) -> std::io::Result<usize> {
        if self.pos < 80 {
            let n = out.len().min((80 - self.pos) as usize);
            out[..n].fill(0);
            self.pos += n as u64;
            if self.pos == 80 {
                self.inner.seek(SeekFrom::Start(80))?;
            }
            return Ok(n);
        }
        let n = self.inner.read(out)?;
        self.pos += n as u64;
        Ok(n)
    }
}

impl<R: Read + Seek> Seek for BlankHeader<R> {
    fn seek(&mut self, to: SeekFrom) -> std::io::Result<u64> {
        match to {
            SeekFrom::Start(0) => {
                self.pos = 0;
                self.inner.seek(SeekFrom::Start(0))
            }
            _ => Err(std::io::Error::other(
                "only a seek to the start is supported",
            )),
        }
    }
}

/// Reads into `buf` until it is full or the file ends; returns how many bytes it holds.
fn read_up_to(file: &mut File, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut got = 0;
    while got < buf.len() {
        match file.read(&mut buf[got..])? {
            0 => break,
            n => got += n,
        }
    }
    Ok(got)
}
