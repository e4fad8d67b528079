//! The Gauss points split into contiguous blocks, one per rank (rank r
//! owns block r), and the DEM state cut into blocks and joined back.
//!
//! Work counters: every block counts its own cell evaluations, DEM steps
//! and tangent fallbacks, and every block commits together. The whole
//! state's counters are then the sums of the blocks' counts with the
//! commits of block 0; block 0 carries the counters of a resumed state and
//! the other blocks start from zero, so that the sums hold across restarts
//! on any number of ranks.

use multiscale::{DemState, WorkCounters};
use std::ops::Range;

/// The Gauss points of each of `ranks` ranks: `n` points in contiguous
/// blocks whose sizes differ by at most one.
pub(crate) fn blocks(n: usize, ranks: usize) -> Vec<Range<usize>> {
    (0..ranks)
        .map(|r| r * n / ranks..(r + 1) * n / ranks)
        .collect()
}

/// Block `r` (points `range`) of `state`: block 0 keeps the counters, the
/// others start from zero.
pub(crate) fn cut(state: &DemState, r: usize, range: Range<usize>) -> DemState {
    DemState {
        cells: state.cells[range.clone()].to_vec(),
        strain: state.strain[range.clone()].to_vec(),
        last_increment: state.last_increment[range.clone()].to_vec(),
        last_steps: state.last_steps[range.clone()].to_vec(),
        increment_breaks: state.increment_breaks[range.clone()].to_vec(),
        load_step_mark: state.load_step_mark[range].to_vec(),
        counters: if r == 0 {
            state.counters
        } else {
            WorkCounters::default()
        },
    }
}

/// The whole state's counters from the blocks' (block 0 first).
pub(crate) fn join_counters(blocks: &[WorkCounters]) -> WorkCounters {
    let mut c = WorkCounters {
        commits: blocks.first().map_or(0, |b| b.commits),
        ..WorkCounters::default()
    };
    for b in blocks {
        c.cell_evaluations += b.cell_evaluations;
        c.dem_steps += b.dem_steps;
        c.tangent_fallbacks += b.tangent_fallbacks;
        c.step_refixes += b.step_refixes;
    }
    c
}

/// The whole state from its blocks, in rank order.
pub(crate) fn join(blocks: Vec<DemState>) -> DemState {
    let counters = join_counters(&blocks.iter().map(|b| b.counters).collect::<Vec<_>>());
    let mut s = DemState {
        cells: Vec::new(),
        strain: Vec::new(),
        last_increment: Vec::new(),
        last_steps: Vec::new(),
        increment_breaks: Vec::new(),
        load_step_mark: Vec::new(),
        counters,
    };
    for b in blocks {
        s.cells.extend(b.cells);
        s.strain.extend(b.strain);
        s.last_increment.extend(b.last_increment);
        s.last_steps.extend(b.last_steps);
        s.increment_breaks.extend(b.increment_breaks);
        s.load_step_mark.extend(b.load_step_mark);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix2;

    #[test]
    fn blocks_cover_the_points_in_order() {
        for n in [0, 1, 2, 4, 7, 64, 784] {
            for ranks in 1..6 {
                let b = blocks(n, ranks);
                assert_eq!(b.len(), ranks);
                assert_eq!(b[0].start, 0);
                assert_eq!(b[ranks - 1].end, n);
                for w in b.windows(2) {
                    assert_eq!(w[0].end, w[1].start);
                }
                let sizes: Vec<usize> = b.iter().map(|r| r.len()).collect();
                assert!(sizes.iter().max().unwrap() - sizes.iter().min().unwrap() <= 1);
            }
        }
    }

    /// Cut into blocks and joined back, a state is the same state, for any
    /// number of ranks.
    #[test]
    fn cut_and_join_give_the_state_back() {
        let cell = multiscale::lattice_cell(
            &multiscale::LatticeCell::default(),
            dem::Material::default(),
            dem::DemSettings::default(),
        );
        let mut state = DemState::new(vec![cell; 5]);
        for (g, s) in state.strain.iter_mut().enumerate() {
            *s = Matrix2::new(g as f64, 1.0, 2.0, -(g as f64));
        }
        state.last_steps = vec![3, 1, 4, 1, 5];
        state.counters = WorkCounters {
            cell_evaluations: 10,
            dem_steps: 200,
            commits: 3,
            tangent_fallbacks: 1,
            step_refixes: 0,
        };
        for ranks in 1..=6 {
            let parts = blocks(state.len(), ranks)
                .into_iter()
                .enumerate()
                .map(|(r, range)| cut(&state, r, range))
                .collect();
            assert_eq!(join(parts), state, "{ranks} ranks");
        }
    }
}
