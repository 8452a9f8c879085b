//! Geometry ids and primitive ids, python.md's numbering: geometries count from 0 in the
//! order they are given (in a scene file: each object of each `[[mesh]]` file, files in
//! order, then each sphere), and a face's primitive id is its index within its geometry
//! (0 for a sphere). The Python package, `raylit dataset`'s `ids.exr` and `npz` and
//! `render --pixel` all number through [`GeometryIds`].

use std::ops::Range;

use crate::scene::Scene;

/// The id of nothing (`2^32 - 1`, Open3D's `INVALID_ID`): a miss, or a primitive that no
/// geometry holds.
pub const INVALID_ID: u32 = u32::MAX;

/// One geometry of a scene, given in id order to [`GeometryIds::new`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Geometry {
    /// The scene's faces (`triangles.faces`) in this range: an object of a mesh file, or
    /// a mesh given as arrays.
    Faces(Range<usize>),
    /// The scene's sphere of this index.
    Sphere(usize),
}

/// Per face and sphere of a scene, its geometry id and its primitive id.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct GeometryIds {
    /// Per face, `[geometry id, primitive id]`.
    faces: Vec<[u32; 2]>,
    /// Per sphere, its geometry id.
    spheres: Vec<u32>,
    /// Geometry ids given.
    count: usize,
}

impl GeometryIds {
    /// The ids of a scene of `faces` faces and `spheres` spheres whose geometries are
    /// `geometries`, in id order from 0: a face's primitive id is its index in its range.
    /// A face or sphere of no geometry has [`INVALID_ID`] for both; one of several keeps
    /// the last. Ranges and indices reaching beyond the counts are cut to them.
    #[must_use]
    pub fn new(
        faces: usize,
        spheres: usize,
        geometries: impl IntoIterator<Item = Geometry>,
    ) -> GeometryIds {
        let mut ids = GeometryIds {
            faces: vec![[INVALID_ID; 2]; faces],
            spheres: vec![INVALID_ID; spheres],
            count: 0,
        };
        for (g, geometry) in geometries.into_iter().enumerate() {
            let g = g as u32;
            match geometry {
                Geometry::Faces(range) => {
                    let end = range.end.min(faces);
                    for (k, f) in (range.start..end).enumerate() {
                        ids.faces[f] = [g, k as u32];
                    }
                }
                Geometry::Sphere(i) => {
                    if let Some(s) = ids.spheres.get_mut(i) {
                        *s = g;
                    }
                }
            }
            ids.count += 1;
        }
        ids
    }

    /// The ids of a loaded scene file: each object of each mesh file (`scene.meshes`, each
    /// file's `geometry_faces` from its first face), files in order, then each sphere.
    #[must_use]
    pub fn of_scene(scene: &Scene) -> GeometryIds {
        let objects = scene.meshes.iter().flat_map(|m| {
            (m.geometry_faces.iter()).scan(m.faces.start, |first, &n| {
                let range = *first..*first + n;
                *first += n;
                Some(Geometry::Faces(range))
            })
        });
        let spheres = (0..scene.spheres.len()).map(Geometry::Sphere);
        GeometryIds::new(
            scene.triangles.faces.len(),
            scene.spheres.len(),
            objects.chain(spheres),
        )
    }

    /// Keeps the faces and spheres flagged in `faces` and `spheres` (one flag per face and
    /// sphere, as `Scene::drop_coincident` returns them) with the ids they have: a dropped
    /// face's number is not reused. Missing flags keep theirs.
    pub fn retain(&mut self, faces: &[bool], spheres: &[bool]) {
        let mut keep = faces.iter();
        self.faces.retain(|_| *keep.next().unwrap_or(&true));
        let mut keep = spheres.iter();
        self.spheres.retain(|_| *keep.next().unwrap_or(&true));
    }

    /// `(geometry id, primitive id)` of the renderer's primitive `prim` (the scene's faces,
    /// then its spheres: `PixelHit::prim_id`, `SurfacePoint::prim_id`); [`INVALID_ID`] for
    /// both where no geometry holds it or `prim` is beyond the scene.
    #[must_use]
    pub fn of(&self, prim: u32) -> (u32, u32) {
        let p = prim as usize;
        match self.faces.get(p) {
            Some(&[g, k]) => (g, k),
            None => match self.spheres.get(p - self.faces.len()) {
                Some(&g) if g != INVALID_ID => (g, 0),
                _ => (INVALID_ID, INVALID_ID),
            },
        }
    }

    /// How many geometry ids there are.
    #[must_use]
    pub fn count(&self) -> usize {
        self.count
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two meshes' faces (3 and 2) and spheres between and after them: ids in the order
    /// given, face indices within each range, spheres 0, a face of no geometry invalid,
    /// and after dropping face 1 and sphere 0 the survivors keep their numbers.
    #[test]
    fn ids_follow_the_order_given_and_survive_a_drop() {
        let geometries = [
            Geometry::Faces(0..3),
            Geometry::Sphere(1),
            Geometry::Faces(3..5),
            Geometry::Sphere(0),
        ];
        let mut ids = GeometryIds::new(6, 2, geometries);
        assert_eq!(ids.count(), 4);
        let faces: Vec<(u32, u32)> = (0..6).map(|p| ids.of(p)).collect();
        let want = [(0, 0), (0, 1), (0, 2), (2, 0), (2, 1)];
        assert_eq!(faces[..5], want);
        assert_eq!(faces[5], (INVALID_ID, INVALID_ID));
        assert_eq!([ids.of(6), ids.of(7)], [(3, 0), (1, 0)]);
        assert_eq!(ids.of(8), (INVALID_ID, INVALID_ID));
        ids.retain(&[true, false, true, true, true, true], &[false, true]);
        let kept: Vec<(u32, u32)> = (0..6).map(|p| ids.of(p)).collect();
        assert_eq!(
            kept,
            [
                (0, 0),
                (0, 2),
                (2, 0),
                (2, 1),
                (INVALID_ID, INVALID_ID),
                (1, 0)
            ]
        );
    }
}
