//! `solve` and `mesh`: one equilibrium, and the facts of a scenario's mesh.

use super::load;
use serde_json::json;
use softreach::actuation::ActuatorKind;
use softreach::error::Error;
use softreach::io::vtu::{CellField, PointField, write_vtu};
use softreach::mesh::Order;
use softreach::mesh::quality::{quality_stats, radius_ratio};
use softreach::statics::Model;
use softreach::statics::{LOAD_LIMIT_TOL, StaticSolver, Unsolved};
use std::fmt::Write as _;
use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

pub(crate) fn cmd_solve(
    out: &mut String,
    path: &Path,
    u: Option<Vec<f64>>,
    json: bool,
    vtu: Option<&Path>,
) -> Result<ExitCode, Error> {
    let (sc, model, _) = load(path)?;
    let nu = model.n_actuators();
    let u = u.unwrap_or_else(|| vec![0.0; nu]);
    if u.len() != nu {
        return Err(Error::Usage(format!(
            "--u has {} values but the scenario has {nu} actuators ({})",
            u.len(),
            softreach::actuation::names(&model.actuators)
        )));
    }
    for (k, (t, &uk)) in model.actuators.iter().zip(&u).enumerate() {
        if let Some(problem) = t.bounds_problem(uk) {
            return Err(Error::Usage(format!("--u value {} for {problem}", k + 1)));
        }
    }
    let mut solver = StaticSolver::new(&model, sc.newton_settings())?;
    let t0 = Instant::now();
    let eq = match solver.solve_or_limit(&model, &u, LOAD_LIMIT_TOL) {
        Ok(eq) => eq,
        Err(Unsolved { error, limit }) => {
            if json
                && let Error::NotConverged {
                    message,
                    iterations,
                    residual,
                } = &error
            {
                let highest = limit.as_ref().map(|l| {
                    let p = model.effector_position(&l.equilibrium.q);
                    let values = model.actuator_values(&l.equilibrium.q, &mut Default::default());
                    json!({
                        "fraction": l.reached,
                        "u": l.equilibrium.u,
                        "failed_fraction": l.failed,
                        "tolerance": l.tolerance,
                        "residual": l.equilibrium.residual,
                        "effector": [p.x, p.y, p.z],
                        "cavity_volumes": cavity_volumes(&model, &values),
                    })
                });
                let js = json!({
                    "u": u, "converged": false, "iterations": iterations, "residual": residual,
                    "wall_seconds": t0.elapsed().as_secs_f64(), "message": message,
                    "highest_reached": highest,
                });
                wln!(out, "{}", serde_json::to_string_pretty(&js).expect("json"));
            }
            return Err(error);
        }
    };
    let wall = t0.elapsed().as_secs_f64();
    let p = model.effector_position(&eq.q);
    let d = p - model.effector_rest();
    // g_k per actuator: a tendon's length, minus a cavity's volume.
    let values = model.actuator_values(&eq.q, &mut Default::default());
    let lengths = of_kind(&model, &values, ActuatorKind::Tendon, 1.0);
    let volumes = cavity_volumes(&model, &values);
    let surface = softreach::mesh::contact::BoundarySurface::new(&model.mesh);
    let contact = model.self_contact(&surface, &eq.q);
    if contact.any() {
        log::warn!("{}", contact_warning(&contact));
    }
    if let Some(path) = vtu {
        write_solution_vtu(path, &model, &eq.q)?;
    }
    if json {
        let js = json!({
            "scenario": path,
            "u": u,
            "effector": [p.x, p.y, p.z],
            "displacement": [d.x, d.y, d.z],
            "converged": eq.converged,
            "iterations": eq.iterations,
            "load_steps": eq.load_steps,
            "factorizations": eq.factorizations,
            "chord_steps": eq.chord_steps,
            "coarse_iterations": eq.coarse_iterations,
            "residual": eq.residual,
            "wall_seconds": wall,
            "free_dofs": model.n_free,
            "tendon_lengths": lengths,
            "cavity_volumes": volumes,
            "self_contact": contact.any(),
            "self_intersecting_triangle_pairs": contact.intersecting_pairs,
            "effector_inside_body": contact.point_inside,
        });
        wln!(out, "{}", serde_json::to_string_pretty(&js).expect("json"));
    } else {
        wln!(out, "scenario     {}", path.display());
        wln!(out, "free dofs    {}", model.n_free);
        if volumes.is_empty() {
            wln!(out, "tensions     {:?} N", u);
        } else {
            for (a, (uk, g)) in model.actuators.iter().zip(u.iter().zip(&values)) {
                let (what, unit) = match a.kind() {
                    ActuatorKind::Tendon => (format!("length {g:.6e} m"), "N"),
                    ActuatorKind::Cavity => (format!("volume {:.6e} m^3", -g), "Pa"),
                };
                wln!(
                    out,
                    "{:<12} {} {uk} {unit}, {what}",
                    a.kind().as_str(),
                    a.name()
                );
            }
        }
        wln!(
            out,
            "effector     ({:.6e}, {:.6e}, {:.6e}) m",
            p.x,
            p.y,
            p.z
        );
        wln!(
            out,
            "displacement ({:.6e}, {:.6e}, {:.6e}) m  |d| = {:.6e} m",
            d.x,
            d.y,
            d.z,
            d.norm()
        );
        wln!(
            out,
            "converged    {} in {} Newton iterations, {} load step(s), residual {:.2e}",
            eq.converged,
            eq.iterations,
            eq.load_steps,
            eq.residual
        );
        if eq.coarse_iterations > 0 {
            wln!(
                out,
                "coarse start {} Newton iterations on the coarser meshes first ([solver] coarse_start)",
                eq.coarse_iterations
            );
        }
        wln!(
            out,
            "self-contact {}",
            if contact.any() {
                contact_warning(&contact)
            } else {
                "none (the deformed surface does not cross itself)".to_string()
            }
        );
        wln!(out, "wall time    {:.3} s", wall);
        if let Some(path) = vtu {
            wln!(out, "wrote        {}", path.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// `sign · g_k` of the actuators of `kind`, in order (`values` holds every g_k).
fn of_kind(model: &Model, values: &[f64], kind: ActuatorKind, sign: f64) -> Vec<f64> {
    (model.actuators.iter().zip(values))
        .filter(|(a, _)| a.kind() == kind)
        .map(|(_, &g)| sign * g)
        .collect()
}

/// Every cavity's volume (m³) from the actuators' g_k = −V.
fn cavity_volumes(model: &Model, values: &[f64]) -> Vec<f64> {
    of_kind(model, values, ActuatorKind::Cavity, -1.0)
}

/// Deformed mesh with displacement (m) and von Mises Cauchy stress (Pa) per element.
pub(crate) fn write_solution_vtu(path: &Path, model: &Model, q: &[f64]) -> Result<(), Error> {
    let x = model.positions(q);
    let disp = model.displacements(q);
    let vm = softreach::fem::model::von_mises_per_element(model, q);
    write_vtu(
        path,
        &x,
        &model.mesh,
        &[PointField::Vector("displacement", &disp)],
        &[CellField::Scalar("von_mises", &vm)],
    )
}

pub(crate) fn cmd_mesh(
    out: &mut String,
    path: &Path,
    json: bool,
    vtu: Option<&Path>,
) -> Result<ExitCode, Error> {
    let (sc, model, report) = load(path)?;
    let mesh = &model.mesh;
    let refine = sc.refine();
    let q = quality_stats(mesh);
    let (lo, hi) = mesh.bounding_box();
    let fixed_nodes = mesh.n_nodes() - model.n_free / 3;
    // Through the elements' quadrature: a quadratic element's volume includes its curved faces.
    let volume: f64 = model.elements.iter().map(|el| el.volume()).sum();
    let order = mesh.order();
    let elements = match order {
        Order::Linear => "linear (4-node tetrahedra)",
        Order::Quadratic => "quadratic (10-node tetrahedra)",
    };
    if let Some(p) = vtu {
        let rr: Vec<f64> = mesh
            .tets
            .iter()
            .map(|t| radius_ratio(&mesh.nodes, t))
            .collect();
        // Each element's material: 0 the default, k region k.
        let material: Vec<f64> = (0..mesh.n_tets())
            .map(|e| {
                model
                    .element_materials
                    .of_element
                    .get(e)
                    .map_or(0.0, |&k| f64::from(k))
            })
            .collect();
        let fixed: Vec<f64> = (0..mesh.n_nodes())
            .map(|n| {
                if model.dof_map[3 * n] == softreach::fem::assembly::NONE {
                    1.0
                } else {
                    0.0
                }
            })
            .collect();
        write_vtu(
            p,
            &mesh.nodes,
            mesh,
            &[PointField::Scalar("fixed", &fixed)],
            &[
                CellField::Scalar("radius_ratio", &rr),
                CellField::Scalar("material", &material),
            ],
        )?;
    }
    let pe = model.effector_rest();
    // The default material, then each region's, with the elements that take it.
    let counts = model.element_materials.counts(mesh.n_tets());
    let materials: Vec<(String, String, softreach::fem::material::Material, usize)> =
        std::iter::once((
            "default".to_string(),
            "[material]".to_string(),
            model.material,
        ))
        .chain(
            sc.region_names()
                .into_iter()
                .zip(&sc.spec.material.region)
                .zip(&model.element_materials.regions)
                .map(|((name, r), m)| {
                    let region = match (&r.bbox, &r.volume) {
                        (Some(b), _) => format!(
                            "box ({}, {}, {}) .. ({}, {}, {}) m",
                            b[0][0], b[0][1], b[0][2], b[1][0], b[1][1], b[1][2]
                        ),
                        (None, Some(g)) => format!("physical volume {g}"),
                        (None, None) => String::new(),
                    };
                    (name, region, *m)
                }),
        )
        .zip(counts)
        .map(|((name, region, m), n)| (name, region, m, n))
        .collect();
    let symmetries: Vec<String> = softreach::fem::symmetry::symmetries(&model)
        .iter()
        .map(|s| s.describe())
        .collect();
    if json {
        let js = json!({
            "scenario": path,
            "symmetries": symmetries,
            "nodes": mesh.n_nodes(),
            "tets": mesh.n_tets(),
            "order": order.degree(),
            "refine": refine,
            "fixed_nodes": fixed_nodes,
            "free_dofs": model.n_free,
            "volume": volume,
            "bounding_box": [[lo.x, lo.y, lo.z], [hi.x, hi.y, hi.z]],
            "quality": q,
            "reoriented": report.reoriented.len(),
            "dropped_nodes": report.dropped_nodes,
            "skipped_cells": report.skipped_cells,
            "tendons": model.actuators.iter().filter(|a| a.kind() == ActuatorKind::Tendon).count(),
            "actuators": softreach::statics::model::input_infos(&model),
            "effector": [pe.x, pe.y, pe.z],
            "stiffness_nnz": model.pattern.nnz(),
            "materials": materials.iter().map(|(name, region, m, n)| json!({
                "name": name,
                "region": region,
                "model": m.model,
                "young": m.young,
                "poisson": m.poisson,
                "density": m.density,
                "fibres": m.fibre.map(|f| match f.hoop {
                    Some(h) => json!({
                        "stiffness": f.stiffness,
                        "hoop": [h.axis.x, h.axis.y, h.axis.z],
                        "origin": [h.origin.x, h.origin.y, h.origin.z],
                    }),
                    None => json!({
                        "stiffness": f.stiffness,
                        "direction": [f.direction.x, f.direction.y, f.direction.z],
                    }),
                }),
                "elements": n,
            })).collect::<Vec<_>>(),
        });
        wln!(out, "{}", serde_json::to_string_pretty(&js).expect("json"));
    } else {
        wln!(out, "scenario      {}", path.display());
        wln!(
            out,
            "nodes         {} ({} fixed)",
            mesh.n_nodes(),
            fixed_nodes
        );
        if refine > 0 {
            wln!(
                out,
                "tetrahedra    {} ([mesh] refine = {refine}: {} per element of the input)",
                mesh.n_tets(),
                8usize.pow(refine as u32)
            );
        } else {
            wln!(out, "tetrahedra    {}", mesh.n_tets());
        }
        wln!(out, "elements      {elements}");
        wln!(out, "free dofs     {}", model.n_free);
        wln!(out, "volume        {:.6e} m^3", volume);
        wln!(
            out,
            "bounding box  ({:.4}, {:.4}, {:.4}) .. ({:.4}, {:.4}, {:.4}) m",
            lo.x,
            lo.y,
            lo.z,
            hi.x,
            hi.y,
            hi.z
        );
        wln!(
            out,
            "quality       radius ratio min {:.3} (element {}), mean {:.3}",
            q.min,
            q.worst_element,
            q.mean
        );
        wln!(
            out,
            "edges         {:.3e} .. {:.3e} m",
            q.min_edge,
            q.max_edge
        );
        if materials.len() == 1 {
            let m = &materials[0].2;
            wln!(
                out,
                "material      {}, E {:e} Pa, nu {}, density {} kg/m^3{}",
                material_name(m),
                m.young,
                m.poisson,
                m.density,
                fibre_text(m)
            );
        } else {
            wln!(
                out,
                "materials     {} (each element takes the last region that contains it)",
                materials.len()
            );
            for (name, region, m, n) in &materials {
                wln!(
                    out,
                    "  {name:<11} {n} elements, {}, E {:e} Pa, nu {}, density {} kg/m^3{}: {region}",
                    material_name(m),
                    m.young,
                    m.poisson,
                    m.density,
                    fibre_text(m)
                );
            }
        }
        wln!(out, "actuators     {}", model.n_actuators());
        for (k, a) in model.actuators.iter().enumerate() {
            wln!(
                out,
                "  u{}          {} {}, {} {} .. {} {}",
                k + 1,
                a.kind().as_str(),
                a.name(),
                a.kind().input(),
                a.lower(),
                a.upper(),
                a.kind().unit()
            );
        }
        wln!(
            out,
            "effector      ({:.6}, {:.6}, {:.6}) m",
            pe.x,
            pe.y,
            pe.z
        );
        if symmetries.is_empty() {
            wln!(
                out,
                "symmetry      none about x = 0 or y = 0 (a boundary sweep solves every ray)"
            );
        } else {
            wln!(
                out,
                "symmetry      {} (a boundary sweep copies mirrored rays)",
                symmetries.join("; ")
            );
        }
        if !report.reoriented.is_empty() || report.dropped_nodes > 0 || report.skipped_cells > 0 {
            wln!(
                out,
                "import        {} elements reoriented, {} unused nodes dropped, {} non-tetrahedral cells skipped",
                report.reoriented.len(),
                report.dropped_nodes,
                report.skipped_cells
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// The material law's name as a scenario file spells it (its serde name).
fn material_name(m: &softreach::fem::material::Material) -> String {
    serde_json::to_value(m.model)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

/// What a solve's self-contact check found, in words.
fn contact_warning(c: &softreach::mesh::contact::SelfContact) -> String {
    let mut parts = Vec::new();
    if c.intersecting_pairs > 0 {
        let faces = c
            .first_pair
            .map(|(a, b)| format!(", first between boundary faces {a} and {b}"))
            .unwrap_or_default();
        parts.push(format!(
            "the deformed surface passes through itself ({} triangle pairs cross{faces})",
            c.intersecting_pairs
        ));
    }
    if c.point_inside {
        parts.push("the effector lies inside another part of the body".to_string());
    }
    format!(
        "{}: the equilibrium is unphysical (the model has no contact forces)",
        parts.join("; ")
    )
}

/// `", fibres ..."` for a fibre-reinforced material, else empty.
fn fibre_text(m: &softreach::fem::material::Material) -> String {
    match m.fibre {
        None => String::new(),
        Some(f) => match f.hoop {
            Some(h) => format!(
                ", hoop fibres k {:e} Pa about ({}, {}, {}) through ({}, {}, {}) m",
                f.stiffness, h.axis.x, h.axis.y, h.axis.z, h.origin.x, h.origin.y, h.origin.z
            ),
            None => format!(
                ", fibres k {:e} Pa along ({}, {}, {})",
                f.stiffness, f.direction.x, f.direction.y, f.direction.z
            ),
        },
    }
}
