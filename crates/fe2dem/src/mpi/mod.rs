//! The distributed run on MPI ranks (cargo feature `mpi`; README, "MPI").
//!
//! Under `mpirun -np N fe2dem …`, rank 0 runs the command as without MPI
//! (the FEM, the outputs, the log, the progress: one voice) and the other
//! ranks serve it: each keeps the cells of its block of Gauss points and
//! evaluates them when rank 0 sends their ∇Δu ([`material`]). With one
//! rank, or without `mpirun`, the run is the threaded one.
//!
//! - [`Session`]: MPI set up in `main`; rank 0 goes on with the command,
//!   the workers [`Session::serve`]; [`Session::finish`] ends all.
//! - Failures: a panic on any rank prints its message and aborts every rank
//!   (`MPI_Abort`); an error on rank 0 (bad input, a load step that does
//!   not converge) releases and stops the workers before rank 0 exits with
//!   its status. No rank waits for one that has gone.
//! - Files: `protocol` (the messages), `blocks` (the Gauss points' blocks,
//!   the state cut and joined), `material` ([`RankMaterial`] on rank 0, the
//!   workers' loop).

mod blocks;
pub mod material;
mod protocol;

pub use material::RankMaterial;

use crate::run::Backend;
use dem::Rve;
use fem::{FemState, Mesh};
use mpi::environment::Universe;
use mpi::topology::{Communicator, SimpleCommunicator};
use multiscale::{BiaxialConfig, BiaxialRun, DemMaterial, DemState, StepRow};
use protocol::{Command, Order, receive, send};
use std::sync::OnceLock;

/// This process's place among the ranks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Cluster {
    /// This rank.
    pub rank: usize,
    /// Ranks in all.
    pub size: usize,
}

static CLUSTER: OnceLock<Cluster> = OnceLock::new();

impl Cluster {
    /// The ranks of this run when there are several (rank 0 asks this to
    /// spread the cells); `None` on one rank or before [`Session::init`].
    pub fn current() -> Option<Cluster> {
        CLUSTER.get().copied().filter(|c| c.size > 1)
    }
}

/// MPI, set up for the life of the process (dropping it finalises MPI).
pub struct Session {
    universe: Option<Universe>,
    cluster: Cluster,
}

impl Session {
    /// Initialises MPI (calls from any thread, one at a time: the run's
    /// rayon pool makes them) and installs the panic hook that ends all
    /// ranks.
    pub fn init() -> Session {
        let (universe, _level) = mpi::initialize_with_threading(mpi::Threading::Serialized)
            .expect("MPI is initialised once");
        let world = universe.world();
        let cluster = Cluster {
            rank: world.rank() as usize,
            size: world.size() as usize,
        };
        let _ = CLUSTER.set(cluster);
        if cluster.size > 1 {
            let default = std::panic::take_hook();
            std::panic::set_hook(Box::new(move |info| {
                default(info);
                eprintln!(
                    "fe2dem: rank {} of {} failed; ending all ranks",
                    cluster.rank, cluster.size
                );
                SimpleCommunicator::world().abort(101);
            }));
        }
        Session {
            universe: Some(universe),
            cluster,
        }
    }

    /// Whether this is rank 0 (which runs the command).
    pub fn is_root(&self) -> bool {
        self.cluster.rank == 0
    }

    /// A worker's life: serve each run's block of cells until rank 0 says
    /// stop. The worker prints nothing.
    pub fn serve(&self) {
        loop {
            let (cmd, _) = receive::<Command>(0);
            let (material, threads) = match cmd {
                Command::Fresh {
                    template,
                    strengths,
                    options,
                    threads,
                } => {
                    let mut m = DemMaterial::from_template(&template, &strengths);
                    m.set_options(options);
                    (m, threads)
                }
                Command::Resume {
                    state,
                    options,
                    threads,
                } => {
                    let mut m = DemMaterial::from_state(*state);
                    m.set_options(options);
                    (m, threads)
                }
                Command::Stop => return,
                other => panic!("{other:?} ordered before the cells were set up"),
            };
            let mut b = rayon::ThreadPoolBuilder::new();
            if let Some(n) = threads {
                b = b.num_threads(n);
            }
            let pool = b.build().expect("building the worker's thread pool");
            if pool.install(|| material::serve_block(material)) {
                return;
            }
        }
    }

    /// Ends the run: rank 0 stops the workers; MPI is finalised.
    pub fn finish(mut self) {
        if self.is_root() {
            for r in 1..self.cluster.size {
                send(r as i32, &Order::Stop);
            }
        }
        drop(self.universe.take());
    }
}

/// The cells on the ranks of `cluster`, each worker evaluating on
/// `threads` threads (rank 0 on the run's pool).
pub(crate) struct Ranks {
    cluster: Cluster,
    threads: Option<usize>,
}

impl Ranks {
    pub(crate) fn new(cluster: Cluster, threads: Option<usize>) -> Self {
        Self { cluster, threads }
    }
}

impl Backend for Ranks {
    type Material = RankMaterial;

    /// The cells of `BiaxialRun::new`, made on their ranks.
    fn fresh(
        &self,
        config: BiaxialConfig,
        template: &Rve,
    ) -> anyhow::Result<BiaxialRun<RankMaterial>> {
        let mesh = Mesh::rectangle(config.width, config.height, config.nx, config.ny)?;
        let mean = [
            template.material.normal_cohesion,
            template.material.shear_cohesion,
        ];
        let strengths = config.heterogeneity.strengths(&mesh, mean)?;
        let material = RankMaterial::fresh(
            self.cluster.size,
            template,
            &strengths,
            config.cells,
            self.threads,
        );
        Ok(BiaxialRun::with_material(config, mesh, material)?)
    }

    fn resume(
        &self,
        config: BiaxialConfig,
        fem: FemState,
        dem: DemState,
        rows: Vec<StepRow>,
    ) -> anyhow::Result<BiaxialRun<RankMaterial>> {
        multiscale::check_state(&fem, &dem)?;
        let material =
            RankMaterial::from_state(self.cluster.size, &dem, config.cells, self.threads);
        drop(dem);
        Ok(BiaxialRun::from_parts(config, fem, material, rows)?)
    }
}
