//! The coupled drained biaxial test (`docs/model.md`, "Coupling" and
//! "Boundary conditions"; paper Fig. 4): a structured Q8 mesh
//! with one DEM cell per Gauss point, displacement-controlled load steps.
//!
//! Set-up: every cell starts as a clone of one packing (`template`),
//! assumed consolidated isotropically at σ₃, with its bond strengths from
//! the [`Heterogeneity`]. The FEM takes the initial stress from the material
//! itself: before the first step the Newton solver evaluates every cell at
//! ∇Δu = 0, so the specimen starts in equilibrium with the confining
//! pressure σ₃ when the template's stress is σ₃ I (compression positive);
//! [`BiaxialRun::initial_stress`] reports the template's stress for a check.
//!
//! Each load step shortens the specimen by Δε₁ · ly ([`fem::Biaxial`]);
//! the hydrostatic variants ramp a pressure on the left, right and top
//! edges ([`fem::Hydrostatic`]) or shorten both axes by Δε of their initial
//! lengths ([`fem::HydrostaticStrain`]). The Newton solver cuts it into sub-steps when needed, the material
//! commits each converged sub-step, and the debonding of the load step is
//! counted from [`DemMaterial::mark_load_step`].

use dem::{BondBreaks, Rve, homogenize};
use fem::{BatchMaterial, Biaxial, FemState, LoadStep, Mesh, NewtonSettings, Solver, StepReport};
use nalgebra::Matrix2;
use serde::{Deserialize, Serialize};

use crate::error::MultiscaleError;
use crate::heterogeneity::Heterogeneity;
use crate::material::{CellOptions, DebondTotals, DemMaterial, DemState, WorkCounters};

/// Everything that defines a coupled biaxial run (plain data).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BiaxialConfig {
    /// Specimen width lx (m); the paper's is 0.05.
    pub width: f64,
    /// Specimen height ly (m); the paper's is 0.05.
    pub height: f64,
    /// Elements in x (14 in the paper, 28 for the mesh study).
    pub nx: usize,
    /// Elements in y.
    pub ny: usize,
    /// Confining pressure σ₃ (Pa, compression positive).
    pub confining_pressure: f64,
    /// Axial strain per load step Δε₁ (1e-3 = the original's 0.1 %).
    pub strain_increment: f64,
    /// Number of load steps.
    pub steps: usize,
    /// Newton settings.
    pub newton: NewtonSettings,
    /// How the cells are evaluated (tangent, DEM step rule).
    #[serde(default)]
    pub cells: CellOptions,
    /// Bond-strength heterogeneity; the means are the template's C_n, C_t.
    pub heterogeneity: Heterogeneity,
    /// Hydrostatic loading instead of biaxial: the pressure on the left,
    /// right and top edges is ramped linearly from `confining_pressure` to
    /// this value (Pa) over `steps` steps (the bottom is supported; σ1 is
    /// then the bottom reaction). `None`: the biaxial test, or the
    /// hydrostatic test under strain control.
    #[serde(default)]
    pub hydrostatic_to: Option<f64>,
    /// Hydrostatic loading under strain control instead of biaxial: each
    /// load step shortens the height and the width by `strain_increment` of
    /// their initial lengths (top and right edges moved in, bottom and left
    /// edges smooth supports; σ1 and σ3 are the top and right reactions).
    /// Excludes `hydrostatic_to`.
    #[serde(default)]
    pub hydrostatic_strain: bool,
}

/// The Newton settings the study of `docs/newton_study.md` chose for the
/// DEM cells (a case file without `[newton]` gets the same): the force
/// test at 1e-2, at most 40 iterations per sub-step (a step in which a band
/// forms takes 15–30), 4 halvings, Aitken relaxation, nothing accepted out
/// of balance.
pub fn default_newton() -> NewtonSettings {
    NewtonSettings {
        criterion: fem::Criterion::Force { tol: 1e-2 },
        max_iterations: 40,
        max_cuts: 4,
        aitken: true,
        accept_unconverged: false,
        ..NewtonSettings::default()
    }
}

impl Default for BiaxialConfig {
    /// The paper's specimen (50 mm × 50 mm, 14 × 14) at σ₃ = 10 MPa,
    /// 0.1 % per step, homogeneous, 1 step.
    fn default() -> Self {
        Self {
            width: 0.05,
            height: 0.05,
            nx: 14,
            ny: 14,
            confining_pressure: 10e6,
            strain_increment: 1e-3,
            steps: 1,
            newton: default_newton(),
            cells: CellOptions::default(),
            heterogeneity: Heterogeneity::Homogeneous,
            hydrostatic_to: None,
            hydrostatic_strain: false,
        }
    }
}

/// Global response after one load step. **Compression positive**.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepRow {
    /// Load steps done (1 after the first).
    pub step: usize,
    /// Axial strain ε₁ (top shortening / initial height).
    pub eps1: f64,
    /// Axial stress σ₁ (top reaction / current top length, Pa; the
    /// bottom's under a hydrostatic pressure ramp).
    pub sigma1: f64,
    /// Confining stress σ₃ (Pa): the applied pressure, or under hydrostatic
    /// strain control the right reaction / current right length.
    pub sigma3: f64,
    /// Deviatoric stress q = σ₁ − σ₃ (Pa).
    pub q: f64,
    /// Lateral strain ε₃ (negative when the specimen bulges).
    pub eps3: f64,
    /// Specimen volumetric strain (area).
    pub eps_v: f64,
    /// Mean porosity of the cells.
    pub mean_porosity: f64,
    /// Bonds broken in this load step, all Gauss points, by mode.
    pub debond_step: BondBreaks,
    /// Bonds broken since cementation, all Gauss points, by mode.
    pub debond_total: BondBreaks,
    /// Newton iterations of the step (abandoned sub-steps included).
    pub newton_iterations: usize,
    /// Step cuts (halvings).
    pub cuts: usize,
    /// Sub-steps accepted without convergence (only with
    /// `NewtonSettings::accept_unconverged`).
    #[serde(default)]
    pub unconverged: usize,
    /// The largest force ratio ‖R‖/‖f‖ left by an accepted sub-step
    /// ([`fem::StepReport::accepted_force_ratio`]).
    #[serde(default)]
    pub force_ratio: f64,
    /// Cell evaluations in the step.
    pub cell_evaluations: u64,
    /// DEM steps in the step, all cells.
    pub dem_steps: u64,
    /// Damped pseudo-steps committed out of equilibrium on the way to the
    /// step's end state (`fem::StepReport::holds`; 0 without damped holds).
    pub holds: usize,
}

/// What the driver asks of a material besides [`BatchMaterial`]: the
/// bookkeeping behind a [`StepRow`]. The defaults are those of a material
/// without cells (no porosity, debonding or cell work), such as
/// [`fem::LinearElastic`] for the elastic check of a set-up.
pub trait RunMaterial: BatchMaterial {
    /// Called before each load step (debonding per load step counts from here).
    fn mark_load_step(&mut self) {}
    /// The cells' work so far.
    fn counters(&self) -> WorkCounters {
        WorkCounters::default()
    }
    /// Mean porosity of the cells.
    fn mean_porosity(&self) -> f64 {
        0.0
    }
    /// Debonding summed over the Gauss points.
    fn debond_totals(&self) -> DebondTotals {
        DebondTotals::default()
    }
    /// The error for a zero diagonal of the tangent at `node` on `mesh`, with
    /// what the material knows of its cause; `None`: the solver's own error.
    fn singular(
        &self,
        _mesh: &Mesh,
        _node: usize,
        _component: usize,
        _value: f64,
    ) -> Option<MultiscaleError> {
        None
    }
}

impl RunMaterial for fem::LinearElastic {}

impl RunMaterial for DemMaterial {
    fn mark_load_step(&mut self) {
        DemMaterial::mark_load_step(self);
    }

    fn counters(&self) -> WorkCounters {
        DemMaterial::counters(self)
    }

    fn mean_porosity(&self) -> f64 {
        DemMaterial::mean_porosity(self)
    }

    fn debond_totals(&self) -> DebondTotals {
        DemMaterial::debond_totals(self)
    }

    /// The cells of the Gauss points around `node`, and the likely cause.
    fn singular(
        &self,
        mesh: &Mesh,
        node: usize,
        component: usize,
        value: f64,
    ) -> Option<MultiscaleError> {
        Some(singular_cells(mesh, node, component, value, |gs| {
            gs.iter().map(|&g| self.cell(g).clone()).collect()
        }))
    }
}

/// The error for a zero diagonal of the tangent at `node`: the Gauss
/// points around it, and what their cells (`cells_of` gives them, in the
/// order asked) say of the likely cause. One source for every material of
/// DEM cells, wherever the cells live.
pub fn singular_cells(
    mesh: &Mesh,
    node: usize,
    component: usize,
    value: f64,
    cells_of: impl FnOnce(&[usize]) -> Vec<Rve>,
) -> MultiscaleError {
    let ge = mesh.gauss_per_element();
    let gauss_points: Vec<usize> = mesh
        .elements()
        .iter()
        .enumerate()
        .filter(|(_, nodes)| nodes.contains(&node))
        .flat_map(|(e, _)| (0..ge).map(move |l| e * ge + l))
        .collect();
    let cells = cells_of(&gauss_points);
    let mut notes = Vec::new();
    for (&g, cell) in gauss_points.iter().zip(&cells) {
        let loaded = (0..cell.pairs.len())
            .filter(|&p| cell.pairs.state[p] != dem::PairState::Open)
            .count();
        let s = dem::homogenize::stress(cell);
        if loaded == 0 || s.iter().any(|v| !v.is_finite()) {
            notes.push(format!(
                "cell {g} has {loaded} contacts left, stress xx {:.3e} yy {:.3e} Pa",
                s[(0, 0)],
                s[(1, 1)]
            ));
        }
    }
    let cause = if notes.is_empty() {
        "their cells still carry load; the element may have inverted (a strain step too large)"
            .to_string()
    } else {
        format!(
            "{}; the cells came apart: likely a [material] or [dem] in the case that does not match the packing's stored state (e.g. a different contact modulus), or a strain step too large for the cell",
            notes.join("; ")
        )
    };
    MultiscaleError::SingularTangent {
        node,
        component,
        value,
        gauss_points,
        cause,
    }
}

/// A coupled biaxial run in progress: the FEM solver (with its state), the
/// material (the DEM cells, with their state, unless another is named) and
/// the rows so far. Checkpoint with `solver.state` ([`FemState`]),
/// `material.state()` ([`DemState`]) and `rows`; resume with
/// [`BiaxialRun::from_state`].
pub struct BiaxialRun<M = DemMaterial> {
    /// The run's parameters.
    pub config: BiaxialConfig,
    /// The Newton solver and the FEM state.
    pub solver: Solver,
    /// The material: the cells.
    pub material: M,
    /// Response after each load step so far.
    pub rows: Vec<StepRow>,
    /// Report of the last load step (convergence table), if any.
    pub last_report: Option<StepReport>,
    load: LoadStep,
    /// Per-step loads of a hydrostatic ramp (empty for biaxial and for
    /// hydrostatic strain control, whose steps are all `load`).
    ramp: Vec<LoadStep>,
}

fn newton_err(step: usize) -> impl Fn(fem::NewtonError) -> MultiscaleError {
    move |source| MultiscaleError::Newton { step, source }
}

impl BiaxialRun<DemMaterial> {
    /// Mesh, heterogeneous strengths and cells for `config`; nothing is
    /// solved yet.
    pub fn new(config: BiaxialConfig, template: &Rve) -> Result<Self, MultiscaleError> {
        check_config(&config)?;
        let mesh = Mesh::rectangle(config.width, config.height, config.nx, config.ny)?;
        let mean = [
            template.material.normal_cohesion,
            template.material.shear_cohesion,
        ];
        let strengths = config.heterogeneity.strengths(&mesh, mean)?;
        let mut material = DemMaterial::from_template(template, &strengths);
        material.set_options(config.cells);
        let solver = Solver::new(mesh, config.newton).map_err(newton_err(0))?;
        Ok(Self::assemble(config, solver, material, Vec::new()))
    }

    /// Resume from checkpointed states.
    pub fn from_state(
        config: BiaxialConfig,
        fem: FemState,
        dem: DemState,
        rows: Vec<StepRow>,
    ) -> Result<Self, MultiscaleError> {
        check_config(&config)?;
        check_state(&fem, &dem)?;
        let step = fem.step;
        let solver = Solver::from_state(fem, config.newton).map_err(newton_err(step))?;
        let mut material = DemMaterial::from_state(dem);
        material.set_options(config.cells);
        Ok(Self::assemble(config, solver, material, rows))
    }

    /// Stress of the first cell (compression positive): the specimen starts
    /// in equilibrium when it is ≈ σ₃ I.
    pub fn initial_stress(&self) -> Matrix2<f64> {
        homogenize::stress(self.material.cell(0))
    }

    /// The cells' evaluation settings.
    pub fn set_cell_options(&mut self, options: CellOptions) {
        self.material.set_options(options);
        self.config.cells = options;
    }
}

impl<M: RunMaterial> BiaxialRun<M> {
    /// The same specimen, loading and Newton settings on another material
    /// (one response per Gauss point of `mesh`, which is the mesh of
    /// `config`); `config.cells` and `config.heterogeneity` are not used.
    pub fn with_material(
        config: BiaxialConfig,
        mesh: Mesh,
        material: M,
    ) -> Result<Self, MultiscaleError> {
        check_config(&config)?;
        let solver = Solver::new(mesh, config.newton).map_err(newton_err(0))?;
        Ok(Self::assemble(config, solver, material, Vec::new()))
    }

    /// Resume on another material that holds the checkpointed cells (the
    /// caller has checked them against `fem`'s mesh).
    pub fn from_parts(
        config: BiaxialConfig,
        fem: FemState,
        material: M,
        rows: Vec<StepRow>,
    ) -> Result<Self, MultiscaleError> {
        check_config(&config)?;
        let step = fem.step;
        let solver = Solver::from_state(fem, config.newton).map_err(newton_err(step))?;
        Ok(Self::assemble(config, solver, material, rows))
    }

    fn assemble(config: BiaxialConfig, solver: Solver, material: M, rows: Vec<StepRow>) -> Self {
        let load = if config.hydrostatic_strain {
            let h = fem::HydrostaticStrain::from_strain_increment(
                solver.mesh(),
                config.strain_increment,
            );
            LoadStep::hydrostatic_strain(solver.mesh(), &h)
        } else {
            let b = Biaxial::from_strain_increment(
                solver.mesh(),
                config.confining_pressure,
                config.strain_increment,
            );
            LoadStep::biaxial(solver.mesh(), &b)
        };
        let ramp = match config.hydrostatic_to {
            Some(p1) => fem::Hydrostatic::ramp(config.confining_pressure, p1, config.steps)
                .iter()
                .map(|h| LoadStep::hydrostatic(solver.mesh(), h))
                .collect(),
            None => Vec::new(),
        };
        Self {
            config,
            solver,
            material,
            rows,
            last_report: None,
            load,
            ramp,
        }
    }

    /// Load steps done.
    pub fn steps_done(&self) -> usize {
        self.solver.state.step
    }

    /// Whether all `config.steps` are done.
    pub fn finished(&self) -> bool {
        self.steps_done() >= self.config.steps
    }

    /// The noise floor of the next load step's residual
    /// ([`fem::Solver::noise_probe`]); the state does not advance.
    pub fn noise_probe(
        &mut self,
        iterations: usize,
        eps: &[f64],
    ) -> Result<fem::NoiseProbe, MultiscaleError> {
        let step = self.solver.state.step;
        let load = if self.ramp.is_empty() {
            &self.load
        } else {
            &self.ramp[step.min(self.ramp.len() - 1)]
        };
        self.solver
            .noise_probe(load, &mut self.material, iterations, eps)
            .map_err(newton_err(step))
    }

    /// One load step; appends and returns its row.
    pub fn step(&mut self) -> Result<StepRow, MultiscaleError> {
        let step = self.solver.state.step;
        let before = self.material.counters();
        self.material.mark_load_step();
        let load = if self.ramp.is_empty() {
            &self.load
        } else {
            &self.ramp[step.min(self.ramp.len() - 1)]
        };
        let report = match self.solver.step(load, &mut self.material) {
            Ok(r) => r,
            Err(fem::NewtonError::SingularDof {
                node,
                component,
                value,
            }) => {
                let mesh = self.solver.mesh();
                return Err(match self.material.singular(mesh, node, component, value) {
                    Some(e) => e,
                    None => newton_err(step)(fem::NewtonError::SingularDof {
                        node,
                        component,
                        value,
                    }),
                });
            }
            Err(e) => return Err(newton_err(step)(e)),
        };
        let after = self.material.counters();
        let r = report.response;
        let debond = self.material.debond_totals();
        let row = StepRow {
            step: self.solver.state.step,
            eps1: r.eps1,
            sigma1: r.sigma1,
            sigma3: r.sigma3,
            q: r.sigma1 - r.sigma3,
            eps3: r.eps3,
            eps_v: r.eps_v,
            mean_porosity: self.material.mean_porosity(),
            debond_step: debond.load_step,
            debond_total: debond.total,
            newton_iterations: report.iterations,
            cuts: report.cuts,
            unconverged: report.unconverged,
            force_ratio: report.accepted_force_ratio(),
            cell_evaluations: after.cell_evaluations - before.cell_evaluations,
            dem_steps: after.dem_steps - before.dem_steps,
            holds: report.holds.len(),
        };
        self.rows.push(row);
        self.last_report = Some(report);
        Ok(row)
    }
}

/// Checks a checkpointed DEM state: consistent cells, one per Gauss point
/// of `fem`'s mesh.
pub fn check_state(fem: &FemState, dem: &DemState) -> Result<(), MultiscaleError> {
    dem.check()
        .map_err(|reason| MultiscaleError::InvalidParameter {
            what: "DEM state",
            reason,
        })?;
    let ng = fem.mesh.n_gauss_points();
    if dem.len() != ng {
        return Err(MultiscaleError::CellCount {
            cells: dem.len(),
            gauss_points: ng,
        });
    }
    Ok(())
}

fn check_config(c: &BiaxialConfig) -> Result<(), MultiscaleError> {
    let bad = |what: &'static str, reason: String| {
        Err(MultiscaleError::InvalidParameter { what, reason })
    };
    if !(c.confining_pressure.is_finite() && c.confining_pressure >= 0.0) {
        return bad(
            "confining_pressure",
            format!("{} must be ≥ 0 (Pa)", c.confining_pressure),
        );
    }
    if !(c.strain_increment.is_finite() && c.strain_increment.abs() < 0.1) {
        return bad(
            "strain_increment",
            format!(
                "{} must be finite and below 0.1 per step",
                c.strain_increment
            ),
        );
    }
    if c.hydrostatic_strain && c.hydrostatic_to.is_some() {
        return bad(
            "hydrostatic_strain",
            "strain control excludes a pressure ramp (hydrostatic_to)".into(),
        );
    }
    c.heterogeneity.validate()
}

/// Runs `config.steps` load steps of the coupled biaxial test from cells
/// cloned from `template` (see the module docs); `on_step` sees every row as
/// it is made. Returns the run (rows in `run.rows`).
pub fn run_biaxial(
    config: &BiaxialConfig,
    template: &Rve,
    mut on_step: impl FnMut(&StepRow, &BiaxialRun),
) -> Result<BiaxialRun, MultiscaleError> {
    let mut run = BiaxialRun::new(config.clone(), template)?;
    while !run.finished() {
        let row = run.step()?;
        on_step(&row, &run);
    }
    Ok(run)
}
