//! The static model that every solver takes: a finite-element model ([`FeModel`]) with what
//! solving it shares across solvers, threads and solves.
//!
//! - The ordering and symbolic analysis of the tangent's pattern ([`Model::cholesky`]): made
//!   once, at the first solver of the model, and shared by all later ones.
//! - Its coarser levels ([`Model::set_coarse`]): a coarser model of the same body, loads and
//!   tendons, where a cold solve starts ([`crate::statics::coarse`]).
//!
//! The finite-element model below knows nothing of either: it evaluates energies, residuals
//! and tangents. A `Model` dereferences to its [`FeModel`], so `model.n_free`,
//! `model.assemble_into(..)` and every other evaluation read as before.

use super::coarse::Prolongation;
use super::linear::{CholeskyAnalysis, SparseCholesky};
use crate::error::{Error, Result};
use crate::fem::model::{FeModel, ModelParts};
use std::sync::{Arc, OnceLock};

/// The size of a model, for reports and summaries.
#[derive(Debug, Clone, serde::Serialize)]
pub struct MeshSize {
    /// Nodes.
    pub nodes: usize,
    /// Tetrahedra.
    pub tets: usize,
    /// Free degrees of freedom.
    pub free_dofs: usize,
    /// Actuators (tendons and cavities).
    pub actuators: usize,
    /// Each actuator's kind, name, unit and bounds, in input order (tendons first).
    pub inputs: Vec<InputInfo>,
    /// The fingerprint of the model's mechanics ([`FeModel::fingerprint`]): tells two models
    /// of one mesh size apart, for instance two materials.
    pub model: String,
}

/// One actuator input, as written to `summary.json`.
#[derive(Debug, Clone, serde::Serialize)]
pub struct InputInfo {
    /// `"tendon"` or `"cavity"`.
    pub kind: &'static str,
    /// The actuator's name.
    pub name: String,
    /// `"N"` (a tension) or `"Pa"` (a gauge pressure).
    pub unit: &'static str,
    /// Lower bound.
    pub min: f64,
    /// Upper bound.
    pub max: f64,
}

/// The size of `model`.
pub fn mesh_size(model: &Model) -> MeshSize {
    MeshSize {
        nodes: model.mesh.n_nodes(),
        tets: model.mesh.n_tets(),
        free_dofs: model.n_free,
        actuators: model.n_actuators(),
        inputs: input_infos(model),
        model: model.fingerprint(),
    }
}

/// Each actuator's kind, name, unit and bounds, in input order (tendons first).
pub fn input_infos(model: &FeModel) -> Vec<InputInfo> {
    model
        .actuators
        .iter()
        .map(|a| InputInfo {
            kind: a.kind().as_str(),
            name: a.name().to_string(),
            unit: a.kind().unit(),
            min: a.lower(),
            max: a.upper(),
        })
        .collect()
}

/// A finite-element model ready to be solved: the model, its shared factorization analysis and
/// its coarser levels.
#[derive(Debug, Clone)]
pub struct Model {
    fe: FeModel,
    /// A coarser model of the same body and loads, where a cold static solve starts
    /// ([`Model::set_coarse`]); None for a model without one.
    pub coarse: Option<Arc<Level>>,
    /// The ordering and symbolic analysis of the tangent's pattern, made at the first
    /// [`Model::cholesky`] and shared by every solver of this model after it.
    analysis: OnceLock<Arc<CholeskyAnalysis>>,
}

/// A coarser level of a [`Model`]: the coarser model and the map of its displacements onto
/// the finer model's nodes.
#[derive(Debug, Clone)]
pub struct Level {
    /// The coarser model (itself possibly with a coarser level).
    pub model: Model,
    /// Its displacements carried over to the finer model.
    pub map: Prolongation,
}

impl Level {
    /// The finer model's displacements (free dofs of `fine`, the model this level belongs
    /// to) interpolated from this level's `qc`.
    pub fn prolong(&self, fine: &FeModel, qc: &[f64]) -> Vec<f64> {
        self.map.prolong(&self.model, fine, qc)
    }
}

impl std::ops::Deref for Model {
    type Target = FeModel;

    fn deref(&self) -> &FeModel {
        &self.fe
    }
}

impl From<FeModel> for Model {
    fn from(fe: FeModel) -> Model {
        Model {
            fe,
            coarse: None,
            analysis: OnceLock::new(),
        }
    }
}

impl Model {
    /// Build the finite-element model ([`FeModel::try_new`]), without coarser levels.
    pub fn try_new(parts: ModelParts) -> Result<Model> {
        FeModel::try_new(parts).map(Model::from)
    }

    /// The finite-element model.
    pub fn fe(&self) -> &FeModel {
        &self.fe
    }

    /// A sparse Cholesky workspace for the tangent K (its pattern, [`FeModel::pattern`]). The
    /// ordering and symbolic analysis are done at the first call and shared by all later ones
    /// (every solver, thread and purpose of a run); each call allocates its own numeric factor.
    pub fn cholesky(&self) -> Result<SparseCholesky> {
        let analysis = match self.analysis.get() {
            Some(a) => a.clone(),
            None => {
                // Nested dissection runs on the graph of the dofs' nodes.
                let node = self.fe.dof_nodes();
                let a = Arc::new(CholeskyAnalysis::for_groups(&self.fe.pattern, &node)?);
                // Two threads may both analyse; the first to finish is kept.
                let _ = self.analysis.set(a.clone());
                self.analysis.get().cloned().unwrap_or(a)
            }
        };
        SparseCholesky::with_analysis(analysis)
    }

    /// Give this model a coarser model of the same body, loads and tendons (for example the
    /// same generator with fewer layers, or the same mesh file at order 1): a static solve
    /// from rest then solves the coarse model first and starts Newton here from its
    /// displacement field ([`crate::statics::coarse`]). Errors when the coarse mesh does not
    /// cover this mesh or its tendons differ in number.
    pub fn set_coarse(&mut self, coarse: Model) -> Result<()> {
        if coarse.n_actuators() != self.n_actuators() {
            return Err(Error::InvalidArgument(format!(
                "coarse model has {} tendons, the model {}",
                coarse.n_actuators(),
                self.n_actuators()
            )));
        }
        let map = Prolongation::new(&coarse, &self.fe)?;
        self.coarse = Some(Arc::new(Level { model: coarse, map }));
        Ok(())
    }
}
