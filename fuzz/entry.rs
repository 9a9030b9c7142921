//! The fuzzed entry points, shared by the cargo-fuzz targets (`fuzz_targets/*.rs`) and the
//! corpus replay test (`tests/inputs/fuzz_corpus.rs`), so that both run exactly the same code.
//!
//! Each takes arbitrary bytes and must return without panicking, hanging or allocating without
//! bound; errors are expected and formatted (the formatting locates keys in the input).

use softreach::mesh::TetMesh;
use softreach::scenario::Scenario;

/// Generated meshes above this many tetrahedra are parsed and validated but not built: the
/// library accepts up to `scenario::MAX_GENERATED_TETS`, which is correct but too slow for
/// thousands of executions per second.
pub const FUZZ_MAX_TETS: usize = 5_000;

/// A scenario file: parse, validate and, when that succeeds, build the model (mesh, supports,
/// loads, tendons, effector). Mesh files are not opened (the readers have their own targets).
pub fn scenario(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let sc = match Scenario::parse(text, Some(std::path::Path::new("fuzz.toml"))) {
        Ok(sc) => sc,
        Err(e) => {
            let _ = e.to_string();
            return;
        }
    };
    if sc.spec.mesh.file.is_some() || sc.generated_tets().is_none_or(|n| n > FUZZ_MAX_TETS) {
        return;
    }
    if let Err(e) = sc.build_model() {
        let _ = e.to_string();
    }
}

/// A Gmsh `.msh` file: read it with its physical groups, validate the mesh, put the groups on
/// it (matching the triangles to faces) and, on a small mesh, carry them through one level of
/// refinement.
pub fn gmsh(data: &[u8]) {
    use softreach::mesh::groups::MeshGroups;
    let (raw, groups) = match softreach::mesh::gmsh::read_msh_with_groups(data, None) {
        Ok(r) => r,
        Err(e) => {
            let _ = e.to_string();
            return;
        }
    };
    let index = raw.node_index();
    match TetMesh::try_new(raw, 1.0, None) {
        Ok((m, _)) => {
            let _ = (m.volume(), m.bounding_box());
            let g = MeshGroups::new(groups, &index, &m);
            let _ = (g.file.describe(2), g.file.describe(3));
            if m.n_tets() <= 100
                && let Ok(fine) = softreach::mesh::refine::refine(&m)
            {
                let g = g.refined(&m, &fine);
                let _ = (0..fine.n_tets())
                    .map(|e| g.element_tags(e).len())
                    .sum::<usize>();
            }
        }
        Err(e) => {
            let _ = e.to_string();
        }
    }
}

/// A legacy VTK file: read, then validate the mesh.
pub fn vtk(data: &[u8]) {
    mesh(softreach::mesh::vtk::read_vtk(data, None));
}

fn mesh(raw: softreach::error::Result<softreach::mesh::RawMesh>) {
    match raw.and_then(|raw| TetMesh::try_new(raw, 1.0, None)) {
        Ok((m, _)) => {
            let _ = (m.volume(), m.bounding_box());
        }
        Err(e) => {
            let _ = e.to_string();
        }
    }
}
