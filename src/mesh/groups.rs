//! Physical groups of a mesh file: Gmsh's named sets of volumes and surfaces, carried from the
//! file onto the validated mesh and through refinement.
//!
//! [`crate::mesh::gmsh::read_msh_with_groups`] gives [`PhysicalGroups`]: the `$PhysicalNames`,
//! each tetrahedron's physical tags and the triangles (3- or 6-node) that belong to a group.
//! [`MeshGroups::new`] puts them on the [`TetMesh`] built from the same file:
//!
//! - each tetrahedron keeps its tags; after `refine` levels of uniform refinement element `e`
//!   descends from element `e / 8^levels` ([`crate::mesh::refine`] lists children parent by
//!   parent), whose tags it has;
//! - each triangle is matched, by its corner nodes, to a face of a tetrahedron. A 6-node
//!   triangle must carry the tetrahedron's mid-edge nodes on its edges; a 3-node triangle takes
//!   them (the elevated mid-edge nodes of a linear file at `order = 2`). A triangle that bounds
//!   the mesh is taken outward from its one tetrahedron; one between two tetrahedra from the
//!   tetrahedron on the side its own winding points away from. Triangles that match no face are
//!   kept, by Gmsh element tag, for the error of whoever asks for their group.
//! - [`MeshGroups::refined`] follows a refinement: each face becomes the four faces of its
//!   parent's children that lie on it (the children of element `e` are `8 e .. 8 e + 8`; their
//!   corners are the parent's corners and one new node per parent edge, and a child face lies
//!   on the parent face exactly when its corners are among the face's three corners and the
//!   new nodes of its three edges).
//!
//! Faces are `(element, local face)` pairs, local face `f` the one opposite corner `f`
//! ([`crate::mesh::faces::element_face`]); element order and corners do not change when a
//! mesh is elevated to order 2 or reduced to its corners, so the pairs hold on either.

use super::TetMesh;
use super::faces::{element_face, face_corners};
use std::collections::{BTreeMap, HashMap, HashSet};

/// A `$PhysicalNames` entry: a group's dimension (2 surface, 3 volume), tag and name.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PhysicalName {
    /// 0 (points) to 3 (volumes).
    pub dim: u8,
    /// The group's tag (positive).
    pub tag: i32,
    /// Its name.
    pub name: String,
}

/// A triangle of a physical surface group as read: node indices into the file's
/// [`RawMesh::nodes`](super::RawMesh::nodes).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GroupTriangle {
    /// Gmsh element tag, for messages.
    pub element: u64,
    /// 3 corners, or 3 corners and the nodes on edges (0,1), (1,2), (2,0) (Gmsh order).
    pub nodes: Vec<usize>,
    /// Its physical tags (sorted, at least one).
    pub tags: Vec<i32>,
}

/// What a Gmsh file says about groups besides its tetrahedra.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PhysicalGroups {
    /// `$PhysicalNames`, in file order.
    pub names: Vec<PhysicalName>,
    /// The distinct sets of physical tags (each sorted); set 0 is empty.
    pub tag_sets: Vec<Vec<i32>>,
    /// Per tetrahedron of the [`RawMesh`](super::RawMesh) (same order): the index of its set of
    /// physical tags in `tag_sets`.
    pub tet_tags: Vec<u32>,
    /// Triangles that belong to at least one physical group.
    pub triangles: Vec<GroupTriangle>,
}

impl PhysicalGroups {
    /// The tag of the group of dimension `dim` named `name` in `$PhysicalNames`.
    pub fn tag_of(&self, dim: u8, name: &str) -> Option<i32> {
        self.names
            .iter()
            .find(|n| n.dim == dim && n.name == name)
            .map(|n| n.tag)
    }

    /// The name of group `tag` of dimension `dim`, if `$PhysicalNames` gives one.
    pub fn name_of(&self, dim: u8, tag: i32) -> Option<&str> {
        self.names
            .iter()
            .find(|n| n.dim == dim && n.tag == tag)
            .map(|n| n.name.as_str())
    }

    /// Per physical tag of dimension `dim` (2: triangles, 3: tetrahedra), how many elements
    /// of the file carry it, by tag.
    pub fn element_counts(&self, dim: u8) -> BTreeMap<i32, usize> {
        let mut out = BTreeMap::new();
        match dim {
            3 => {
                let mut per_set = vec![0usize; self.tag_sets.len()];
                for &k in &self.tet_tags {
                    per_set[k as usize] += 1;
                }
                for (set, n) in self.tag_sets.iter().zip(per_set) {
                    if n == 0 {
                        continue;
                    }
                    for &t in set {
                        *out.entry(t).or_insert(0) += n;
                    }
                }
            }
            2 => {
                for t in self.triangles.iter().flat_map(|t| &t.tags) {
                    *out.entry(*t).or_insert(0) += 1;
                }
            }
            _ => {}
        }
        out
    }

    /// The groups of dimension `dim` the file has, in words: `"wall" (tag 7, 48 triangles),
    /// tag 9 (12 triangles)`, named or not, with their element counts; `none` when there are
    /// none.
    pub fn describe(&self, dim: u8) -> String {
        let counts = self.element_counts(dim);
        let what = if dim == 3 { "tetrahedra" } else { "triangles" };
        let mut tags: Vec<i32> = counts.keys().copied().collect();
        for n in self.names.iter().filter(|n| n.dim == dim) {
            if !tags.contains(&n.tag) {
                tags.push(n.tag);
            }
        }
        tags.sort_unstable();
        if tags.is_empty() {
            return "none".into();
        }
        tags.iter()
            .map(|&t| {
                let n = counts.get(&t).copied().unwrap_or(0);
                match self.name_of(dim, t) {
                    Some(name) => format!("\"{name}\" (tag {t}, {n} {what})"),
                    None => format!("tag {t} ({n} {what})"),
                }
            })
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// Sets of physical tags, each stored once (set 0 is the empty set).
#[derive(Debug, Clone)]
pub(crate) struct TagSets {
    sets: Vec<Vec<i32>>,
    index: HashMap<Vec<i32>, u32>,
}

impl Default for TagSets {
    fn default() -> Self {
        TagSets {
            sets: vec![vec![]],
            index: HashMap::from([(vec![], 0)]),
        }
    }
}

impl TagSets {
    /// The index of the set of `tags` (sorted and deduplicated here).
    pub(crate) fn intern(&mut self, mut tags: Vec<i32>) -> u32 {
        tags.sort_unstable();
        tags.dedup();
        if let Some(&k) = self.index.get(&tags) {
            return k;
        }
        let k = self.sets.len() as u32;
        self.sets.push(tags.clone());
        self.index.insert(tags, k);
        k
    }

    /// The index of the union of sets `a` and `b`.
    pub(crate) fn union(&mut self, a: u32, b: u32) -> u32 {
        let mut u = self.sets[a as usize].clone();
        u.extend_from_slice(&self.sets[b as usize]);
        self.intern(u)
    }

    /// Set `k`.
    pub(crate) fn get(&self, k: u32) -> &[i32] {
        &self.sets[k as usize]
    }

    pub(crate) fn into_sets(self) -> Vec<Vec<i32>> {
        self.sets
    }
}

/// Why a triangle of a surface group is not a face of the volume mesh.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TriangleMismatch {
    /// Its corners are not the corners of any tetrahedron's face.
    NotAFace,
    /// It is a 6-node triangle on a mesh of 4-node tetrahedra.
    QuadraticOnLinear,
    /// Its edge nodes are not the mid-edge nodes of the tetrahedron face it matches.
    EdgeNodes,
}

/// The triangles of a surface group that are not faces of the mesh, by Gmsh element tag, of
/// `total` triangles in the group.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SurfaceMismatch {
    /// Triangles in the group.
    pub total: usize,
    /// The offending ones: Gmsh element tag and why.
    pub bad: Vec<(u64, TriangleMismatch)>,
}

impl SurfaceMismatch {
    /// A sentence naming up to five offending triangles and why they do not fit.
    pub fn describe(&self) -> String {
        let mut parts = Vec::new();
        for (kind, why) in [
            (
                TriangleMismatch::NotAFace,
                ("is not a face", "are not faces"),
            ),
            (
                TriangleMismatch::QuadraticOnLinear,
                ("is a 6-node triangle", "are 6-node triangles"),
            ),
            (TriangleMismatch::EdgeNodes, ("carries", "carry")),
        ] {
            let tags: Vec<u64> = self
                .bad
                .iter()
                .filter(|(_, k)| *k == kind)
                .map(|(t, _)| *t)
                .collect();
            if tags.is_empty() {
                continue;
            }
            let shown: Vec<String> = tags.iter().take(5).map(u64::to_string).collect();
            let more = if tags.len() > 5 {
                format!(" and {} more", tags.len() - 5)
            } else {
                String::new()
            };
            let (one, many) = why;
            let verb = if tags.len() == 1 { one } else { many };
            let rest = match kind {
                TriangleMismatch::NotAFace => " of any tetrahedron (match by corner nodes)",
                TriangleMismatch::QuadraticOnLinear => ", but the tetrahedra have 4 nodes",
                TriangleMismatch::EdgeNodes => {
                    " edge nodes that are not the mid-edge nodes of the matching tetrahedron face"
                }
            };
            parts.push(format!(
                "{} of its {} triangles {verb}{rest} (Gmsh elements {}{more})",
                tags.len(),
                self.total,
                shown.join(", ")
            ));
        }
        parts.join("; ")
    }
}

/// A surface group on the mesh: its faces, or why its triangles are not faces.
type Surface = std::result::Result<Vec<(usize, usize)>, SurfaceMismatch>;

/// Physical groups on a validated mesh (and its refinements): each element's tags and each
/// surface group's faces. See the [module documentation](self).
#[derive(Debug, Clone)]
pub struct MeshGroups {
    /// The groups as read (per element of the unrefined mesh).
    pub file: PhysicalGroups,
    /// Elements of the current mesh per element of the unrefined one (`8^levels`).
    children: usize,
    surfaces: BTreeMap<i32, Surface>,
}

impl MeshGroups {
    /// The groups of a file on the mesh validated from it. `node_index` maps the file's node
    /// indices to the mesh's ([`RawMesh::node_index`](super::RawMesh::node_index), taken
    /// before [`TetMesh::try_new`]; `usize::MAX` for a dropped node); the mesh's elements are
    /// the file's tetrahedra in order, as `try_new` keeps them.
    pub fn new(file: PhysicalGroups, node_index: &[usize], mesh: &TetMesh) -> MeshGroups {
        let mut by_tag: BTreeMap<i32, Vec<&GroupTriangle>> = BTreeMap::new();
        for t in &file.triangles {
            for &tag in &t.tags {
                by_tag.entry(tag).or_default().push(t);
            }
        }
        let index = if by_tag.is_empty() {
            HashMap::new()
        } else {
            face_index(mesh)
        };
        let surfaces = by_tag
            .into_iter()
            .map(|(tag, tris)| (tag, match_surface(mesh, &index, node_index, &tris)))
            .collect();
        MeshGroups {
            file,
            children: 1,
            surfaces,
        }
    }

    /// The groups on `fine`, one level of [`crate::mesh::refine`] of `coarse` (the mesh these
    /// groups are on).
    pub fn refined(&self, coarse: &TetMesh, fine: &TetMesh) -> MeshGroups {
        let surfaces = self
            .surfaces
            .iter()
            .map(|(&tag, s)| {
                let s = s.clone().map(|faces| refine_faces(coarse, fine, &faces));
                (tag, s)
            })
            .collect();
        MeshGroups {
            file: self.file.clone(),
            children: self.children * 8,
            surfaces,
        }
    }

    /// The physical tags of element `e` of the current mesh.
    pub fn element_tags(&self, e: usize) -> &[i32] {
        self.file
            .tet_tags
            .get(e / self.children)
            .map_or(&[], |&k| self.file.tag_sets[k as usize].as_slice())
    }

    /// Whether element `e` of the current mesh belongs to volume group `tag`.
    pub fn element_in(&self, e: usize, tag: i32) -> bool {
        self.element_tags(e).contains(&tag)
    }

    /// The faces of surface group `tag` as `(element, local face)` pairs on the current mesh;
    /// `Ok(None)` when no triangle carries the tag, `Err` when some of its triangles are not
    /// faces of the mesh.
    pub fn surface(
        &self,
        tag: i32,
    ) -> std::result::Result<Option<&[(usize, usize)]>, &SurfaceMismatch> {
        match self.surfaces.get(&tag) {
            None => Ok(None),
            Some(Ok(f)) => Ok(Some(f.as_slice())),
            Some(Err(m)) => Err(m),
        }
    }

    /// The node lists ([`element_face`]) of `faces` on `mesh`.
    pub fn face_nodes(mesh: &TetMesh, faces: &[(usize, usize)]) -> Vec<Vec<usize>> {
        faces
            .iter()
            .map(|&(e, f)| element_face(mesh, e, f))
            .collect()
    }
}

/// Every face of every element by its sorted corners: the `(element, local face)` pairs.
fn face_index(mesh: &TetMesh) -> HashMap<[usize; 3], Vec<(usize, usize)>> {
    let mut index: HashMap<[usize; 3], Vec<(usize, usize)>> =
        HashMap::with_capacity(2 * mesh.n_tets());
    for e in 0..mesh.n_tets() {
        for f in 0..4 {
            let mut k = face_corners(mesh, e, f);
            k.sort_unstable();
            index.entry(k).or_default().push((e, f));
        }
    }
    index
}

/// Whether `(a, b, c)` is a cyclic rotation of `(x, y, z)`: the same orientation.
fn same_winding(a: [usize; 3], x: [usize; 3]) -> bool {
    (0..3).any(|r| (0..3).all(|i| a[i] == x[(i + r) % 3]))
}

/// The faces of one surface group's triangles, or its mismatch.
fn match_surface(
    mesh: &TetMesh,
    index: &HashMap<[usize; 3], Vec<(usize, usize)>>,
    node_index: &[usize],
    triangles: &[&GroupTriangle],
) -> Surface {
    let quadratic = !mesh.edge_nodes.is_empty();
    let mut faces = Vec::with_capacity(triangles.len());
    let mut seen = HashSet::new();
    let mut bad = Vec::new();
    let map = |n: usize| node_index.get(n).copied().filter(|&m| m != usize::MAX);
    for t in triangles {
        let mapped: Option<Vec<usize>> = t.nodes[..3].iter().map(|&n| map(n)).collect();
        let Some(corners) = mapped.map(|c| [c[0], c[1], c[2]]) else {
            bad.push((t.element, TriangleMismatch::NotAFace));
            continue;
        };
        let mut key = corners;
        key.sort_unstable();
        let Some(candidates) = index.get(&key) else {
            bad.push((t.element, TriangleMismatch::NotAFace));
            continue;
        };
        if t.nodes.len() == 6 && !quadratic {
            bad.push((t.element, TriangleMismatch::QuadraticOnLinear));
            continue;
        }
        // One element: outward from it. Two: the one the triangle's winding points out of.
        let pick = if candidates.len() == 1 {
            candidates[0]
        } else {
            *candidates
                .iter()
                .find(|&&(e, f)| same_winding(face_corners(mesh, e, f), corners))
                .unwrap_or(&candidates[0])
        };
        if t.nodes.len() == 6 {
            let Some(edge) = t.nodes[3..]
                .iter()
                .map(|&n| map(n))
                .collect::<Option<Vec<_>>>()
            else {
                bad.push((t.element, TriangleMismatch::EdgeNodes));
                continue;
            };
            let face = element_face(mesh, pick.0, pick.1);
            let mid = |a: usize, b: usize| {
                (0..3)
                    .find(|&i| {
                        let (p, q) = (face[i], face[(i + 1) % 3]);
                        (p == a && q == b) || (p == b && q == a)
                    })
                    .map(|i| face[3 + i])
            };
            let agrees = (0..3).all(|i| mid(corners[i], corners[(i + 1) % 3]) == Some(edge[i]));
            if !agrees {
                bad.push((t.element, TriangleMismatch::EdgeNodes));
                continue;
            }
        }
        if seen.insert(key) {
            faces.push(pick);
        }
    }
    if bad.is_empty() {
        Ok(faces)
    } else {
        Err(SurfaceMismatch {
            total: triangles.len(),
            bad,
        })
    }
}

/// The faces of `fine` (one level of uniform refinement of `coarse`) that tile `faces` of
/// `coarse`, each outward from its child as the parent face is from its parent.
pub fn refine_faces(
    coarse: &TetMesh,
    fine: &TetMesh,
    faces: &[(usize, usize)],
) -> Vec<(usize, usize)> {
    let mut out = Vec::with_capacity(4 * faces.len());
    for &(e, f) in faces {
        let t = coarse.tets[e];
        let opposite = t[f];
        let children = 8 * e..8 * e + 8;
        // The ten corners of the children: the parent's four and one new node per edge.
        let mut points: Vec<usize> = children
            .clone()
            .flat_map(|c| fine.tets[c])
            .filter(|&n| n != opposite)
            .collect();
        points.sort_unstable();
        points.dedup();
        // The new nodes on the edges at the opposite corner are the other corners of the one
        // child that has that corner.
        let corner_child = children
            .clone()
            .find(|&c| fine.tets[c].contains(&opposite))
            .expect("a corner child holds each parent corner");
        let off_face: Vec<usize> = fine.tets[corner_child]
            .iter()
            .copied()
            .filter(|n| !t.contains(n))
            .collect();
        points.retain(|n| !off_face.contains(n));
        let before = out.len();
        for c in children {
            for g in 0..4 {
                if face_corners(fine, c, g)
                    .iter()
                    .all(|n| points.binary_search(n).is_ok())
                {
                    out.push((c, g));
                }
            }
        }
        debug_assert_eq!(out.len() - before, 4, "a refined face has four children");
    }
    out
}
