//! Coincident primitives: a face with the same three corners as an earlier face, a sphere
//! equal to an earlier sphere. Only the first of each is kept, which is what OpenGL's
//! default depth test (`GL_LESS`) shows of coincident faces drawn in order; the others can
//! never be seen. Dropping them is also what keeps the BVH build fast: obvhs's PLOC merges
//! one pair of equal boxes per pass, so 40,000 copies of one triangle took over 20 s to
//! build. The pass costs about 85 ms for 2M faces (hash, parallel sort), of a 1.3 s load.

use glam::DVec3;
use rayon::prelude::*;

use super::Scene;

/// Drops every face of `scene` whose corner positions (as a set) are an earlier face's, and
/// every sphere equal to an earlier one (centre, radius); the others keep their order.
/// The meshes' face ranges follow. Returns how many faces and spheres were dropped.
pub(super) fn drop_coincident(scene: &mut Scene) -> (usize, usize) {
    let t = &scene.triangles;
    let corners = |i: usize| {
        let bits = |p: DVec3| p.to_array().map(f64::to_bits);
        let mut c = t.corners(&t.faces[i]).map(bits);
        c.sort_unstable();
        let [a, b, c] = c;
        [a[0], a[1], a[2], b[0], b[1], b[2], c[0], c[1], c[2]]
    };
    let faces = repeats(t.faces.len(), corners);
    let spheres = &scene.spheres;
    let sphere = |i: usize| {
        let s = &spheres[i];
        let [x, y, z] = s.center.to_array().map(f64::to_bits);
        [x, y, z, s.radius.to_bits()]
    };
    let balls = repeats(spheres.len(), sphere);
    let dropped = (count_flags(&faces), count_flags(&balls));
    // The mesh files' geometries lose their dropped faces, where the faces are all theirs
    // (in order), as a loaded scene file's are.
    let geometries = || scene.meshes.iter().flat_map(|m| &m.geometry_faces);
    if geometries().sum::<usize>() == faces.len() {
        let mut first = 0;
        for count in scene.meshes.iter_mut().flat_map(|m| &mut m.geometry_faces) {
            let repeated = count_flags(&faces[first..first + *count]);
            first += *count;
            *count -= repeated;
        }
    }
    // Each mesh file's range of faces, counted in the faces kept.
    let kept_before = |i: usize| i - count_flags(&faces[..i]);
    for m in &mut scene.meshes {
        m.faces = kept_before(m.faces.start)..kept_before(m.faces.end);
    }
    let mut keep = faces.iter().map(|&r| !r);
    scene
        .triangles
        .faces
        .retain(|_| keep.next().unwrap_or(true));
    let mut keep = balls.iter().map(|&r| !r);
    scene.spheres.retain(|_| keep.next().unwrap_or(true));
    dropped
}

/// Per item `0..n`, whether an earlier item has the same `key` (its words): the items
/// sorted by a hash of the key (in parallel), each run of equal hashes compared by key.
fn repeats<const N: usize>(n: usize, key: impl Fn(usize) -> [u64; N] + Sync) -> Vec<bool> {
    // Multiply-rotate mixing (as rustc's FxHash): a few instructions per word, where
    // std's SipHash took most of the pass; equal hashes are compared in full below.
    let hash = |i: usize| {
        (key(i).iter()).fold(0u64, |h, &w| {
            (h.rotate_left(5) ^ w).wrapping_mul(0x517c_c1b7_2722_0a95)
        })
    };
    let mut order: Vec<(u64, u32)> = (0..n)
        .into_par_iter()
        .map(|i| (hash(i), i as u32))
        .collect();
    order.par_sort_unstable();
    let mut repeated = vec![false; n];
    for run in order.chunk_by(|a, b| a.0 == b.0).filter(|r| r.len() > 1) {
        // The first of each distinct key in the run (by index: the run is sorted by it).
        let mut firsts: Vec<[u64; N]> = Vec::new();
        for &(_, i) in run {
            let k = key(i as usize);
            if firsts.contains(&k) {
                repeated[i as usize] = true;
            } else {
                firsts.push(k);
            }
        }
    }
    repeated
}

fn count_flags(flags: &[bool]) -> usize {
    flags.iter().filter(|&&f| f).count()
}
