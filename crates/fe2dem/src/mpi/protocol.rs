//! The messages between rank 0 and the workers, and their transport: each
//! message is one MPI message of postcard bytes (f64 as their 8 bytes, so
//! nothing is rounded on the way). Rank 0 sends an [`Order`] (borrowing
//! what it sends); a worker reads it as the [`Command`] of the same shape
//! and answers the orders that ask for something with one [`Reply`].

use dem::Rve;
use fem::{MaterialError, MaterialResponse};
use mpi::point_to_point::{Destination, MatchedReceiveVec, Source};
use mpi::topology::{Communicator, SimpleCommunicator};
use multiscale::{CellOptions, DebondTotals, DemState, GaussPointOutput, WorkCounters};
use nalgebra::Matrix2;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// What rank 0 tells a worker (sent form; [`Command`] is the received one,
/// variant for variant).
#[derive(Debug, Serialize)]
pub(crate) enum Order<'a> {
    /// Make the block's cells: clones of `template` with the bond strengths
    /// (C_n, C_t) of each of its Gauss points, evaluated on `threads`.
    Fresh {
        template: &'a Rve,
        strengths: &'a [[f64; 2]],
        options: CellOptions,
        threads: Option<usize>,
    },
    /// Take the block of a checkpointed state.
    Resume {
        state: &'a DemState,
        options: CellOptions,
        threads: Option<usize>,
    },
    /// Evaluate the block at its ∇Δu (reply [`Reply::Evaluated`]).
    Evaluate { grad: &'a [Matrix2<f64>] },
    /// [`fem::BatchMaterial::begin_attempt`].
    BeginAttempt { min_steps: u64 },
    /// [`fem::BatchMaterial::commit`].
    Commit,
    /// [`multiscale::DemMaterial::mark_load_step`].
    MarkLoadStep,
    /// Reply [`Reply::Counters`].
    Counters,
    /// Reply [`Reply::Porosities`].
    Porosities,
    /// Reply [`Reply::Debonds`].
    Debonds,
    /// Reply [`Reply::Outputs`]: of these points of the block (local
    /// indices), or of all (`None`).
    Outputs { points: Option<&'a [usize]> },
    /// Reply [`Reply::Cells`]: the committed cells of these local points.
    Cells { points: &'a [usize] },
    /// Reply: the block's committed state (a bare [`DemState`]).
    State,
    /// Drop the block; wait for the next run's cells or the end.
    Release,
    /// End the worker.
    Stop,
}

/// An [`Order`] as a worker reads it.
#[derive(Debug, Deserialize)]
pub(crate) enum Command {
    Fresh {
        template: Box<Rve>,
        strengths: Vec<[f64; 2]>,
        options: CellOptions,
        threads: Option<usize>,
    },
    Resume {
        state: Box<DemState>,
        options: CellOptions,
        threads: Option<usize>,
    },
    Evaluate {
        grad: Vec<Matrix2<f64>>,
    },
    BeginAttempt {
        min_steps: u64,
    },
    Commit,
    MarkLoadStep,
    Counters,
    Porosities,
    Debonds,
    Outputs {
        points: Option<Vec<usize>>,
    },
    Cells {
        points: Vec<usize>,
    },
    State,
    Release,
    Stop,
}

/// A [`MaterialError`] of a block, by its local Gauss point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(crate) enum PointError {
    Failed { local: usize, reason: String },
    NonFinite { local: usize, what: String },
    Other(String),
}

impl PointError {
    /// The error of a block's evaluation.
    pub(crate) fn of(e: MaterialError) -> Self {
        match e {
            MaterialError::Failed {
                gauss_point,
                reason,
            } => PointError::Failed {
                local: gauss_point,
                reason,
            },
            MaterialError::NonFinite { gauss_point, what } => PointError::NonFinite {
                local: gauss_point,
                what: what.to_string(),
            },
            other => PointError::Other(other.to_string()),
        }
    }

    /// The error with the global Gauss point, the block starting at `start`.
    pub(crate) fn global(self, start: usize) -> MaterialError {
        match self {
            PointError::Failed { local, reason } => MaterialError::Failed {
                gauss_point: start + local,
                reason,
            },
            PointError::NonFinite { local, what } => MaterialError::NonFinite {
                gauss_point: start + local,
                what: match what.as_str() {
                    "stress" => "stress",
                    "tangent" => "tangent",
                    _ => "response",
                },
            },
            PointError::Other(reason) => MaterialError::Failed {
                gauss_point: start,
                reason,
            },
        }
    }
}

/// A worker's answer.
#[derive(Debug, Serialize, Deserialize)]
pub(crate) enum Reply {
    /// σ, D of the block's points; the first error, if any; the block's
    /// cell seconds.
    Evaluated {
        out: Vec<MaterialResponse>,
        error: Option<PointError>,
        seconds: f64,
    },
    Counters(WorkCounters),
    Porosities(Vec<f64>),
    Debonds(DebondTotals),
    Outputs(Vec<GaussPointOutput>),
    Cells(Vec<Rve>),
}

/// The longest sleep between two polls of a waiting receive: the most a
/// message waits to be seen.
const MAX_NAP: std::time::Duration = std::time::Duration::from_micros(500);

/// Sends `msg` to `rank`; returns the bytes sent.
pub(crate) fn send<T: Serialize>(rank: i32, msg: &T) -> u64 {
    let bytes = postcard::to_allocvec(msg).expect("encoding an MPI message");
    SimpleCommunicator::world()
        .process_at_rank(rank)
        .send(&bytes[..]);
    bytes.len() as u64
}

/// Receives the next message from `rank`; returns it and its bytes. A
/// message that does not decode is a broken run: this panics (and the
/// panic hook ends all ranks).
///
/// The wait polls, then sleeps between polls (up to [`MAX_NAP`]): a
/// blocking MPI receive spins on its core, and a worker waiting through
/// rank 0's FEM solve and outputs (or rank 0 waiting for the last block)
/// would take that core from the ranks sharing it.
pub(crate) fn receive<T: DeserializeOwned>(rank: i32) -> (T, u64) {
    let world = SimpleCommunicator::world();
    let from = world.process_at_rank(rank);
    let mut nap = std::time::Duration::from_micros(20);
    let mut polls = 0u32;
    let probed = loop {
        if let Some(p) = from.immediate_matched_probe() {
            break p;
        }
        polls += 1;
        if polls < 200 {
            std::thread::yield_now();
        } else {
            std::thread::sleep(nap);
            nap = (nap * 2).min(MAX_NAP);
        }
    };
    let (bytes, _) = probed.matched_receive_vec::<u8>();
    let me = world.rank();
    let msg = postcard::from_bytes(&bytes)
        .unwrap_or_else(|e| panic!("rank {me}: a message from rank {rank} does not decode: {e}"));
    (msg, bytes.len() as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn round_trip(o: &Order<'_>) -> Command {
        postcard::from_bytes(&postcard::to_allocvec(o).unwrap()).unwrap()
    }

    /// Every order reads back as the command of the same variant with the
    /// same contents (the two enums must keep one shape).
    #[test]
    fn orders_read_back_as_their_commands() {
        let cell = multiscale::lattice_cell(
            &multiscale::LatticeCell::default(),
            dem::Material::default(),
            dem::DemSettings::default(),
        );
        let state = DemState::new(vec![cell.clone(), cell.clone()]);
        let strengths = [[1e6, 2e6], [3e6, 4e6]];
        let grad = [Matrix2::new(1e-3, 2e-4, -3e-4, 0.1), Matrix2::zeros()];
        let options = CellOptions::default();
        match round_trip(&Order::Fresh {
            template: &cell,
            strengths: &strengths,
            options,
            threads: Some(3),
        }) {
            Command::Fresh {
                template,
                strengths: s,
                options: o,
                threads,
            } => {
                assert_eq!(*template, cell);
                assert_eq!(s, strengths);
                assert_eq!(o, options);
                assert_eq!(threads, Some(3));
            }
            c => panic!("{c:?}"),
        }
        match round_trip(&Order::Resume {
            state: &state,
            options,
            threads: None,
        }) {
            Command::Resume { state: s, .. } => assert_eq!(*s, state),
            c => panic!("{c:?}"),
        }
        match round_trip(&Order::Evaluate { grad: &grad }) {
            Command::Evaluate { grad: g } => assert_eq!(g, grad),
            c => panic!("{c:?}"),
        }
        match round_trip(&Order::Outputs {
            points: Some(&[1, 4]),
        }) {
            Command::Outputs { points } => assert_eq!(points, Some(vec![1, 4])),
            c => panic!("{c:?}"),
        }
        match round_trip(&Order::Cells { points: &[2] }) {
            Command::Cells { points } => assert_eq!(points, vec![2]),
            c => panic!("{c:?}"),
        }
        match round_trip(&Order::BeginAttempt { min_steps: 120 }) {
            Command::BeginAttempt { min_steps } => assert_eq!(min_steps, 120),
            c => panic!("{c:?}"),
        }
        let unit = [
            (Order::Commit, "Commit"),
            (Order::MarkLoadStep, "MarkLoadStep"),
            (Order::Counters, "Counters"),
            (Order::Porosities, "Porosities"),
            (Order::Debonds, "Debonds"),
            (Order::State, "State"),
            (Order::Release, "Release"),
            (Order::Stop, "Stop"),
        ];
        for (o, name) in unit {
            assert_eq!(format!("{:?}", round_trip(&o)), name);
        }
    }

    #[test]
    fn point_errors_come_back_with_the_global_gauss_point() {
        let e = MaterialError::NonFinite {
            gauss_point: 2,
            what: "tangent",
        };
        assert_eq!(
            PointError::of(e).global(10),
            MaterialError::NonFinite {
                gauss_point: 12,
                what: "tangent"
            }
        );
    }
}
