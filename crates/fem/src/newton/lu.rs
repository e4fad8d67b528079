//! The sparse LU of the tangent (faer, partial pivoting, COLAMD ordering):
//! the symbolic factorisation once per pattern, the numeric one per
//! iteration, both on one thread (`Par::Seq`) so that the results are
//! bitwise reproducible.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::SparseColMatRef;
use faer::sparse::linalg::lu::{LuRef, NumericLu, SymbolicLu, factorize_symbolic_lu};
use faer::{Conj, MatMut, Par};

use crate::assembly::SparsePattern;
use crate::error::NewtonError;

/// The factorisation and its workspaces.
pub(super) struct Lu {
    symbolic: SymbolicLu<usize>,
    numeric: NumericLu<usize, f64>,
    lu_mem: MemBuffer,
    solve_mem: MemBuffer,
}

impl Lu {
    /// The symbolic factorisation of `pattern` and the workspaces of the
    /// numeric factorisation and the solve.
    pub(super) fn new(pattern: &SparsePattern) -> Result<Self, NewtonError> {
        let symbolic =
            factorize_symbolic_lu(pattern.symbolic(), Default::default()).map_err(|e| {
                NewtonError::Singular {
                    detail: format!("symbolic LU failed: {e:?}"),
                }
            })?;
        let lu_req = symbolic.factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default());
        let solve_req = symbolic.solve_in_place_scratch::<f64>(1, Par::Seq);
        let alloc = |r| {
            MemBuffer::try_new(r).map_err(|_| NewtonError::Singular {
                detail: "out of memory for the LU workspace".into(),
            })
        };
        Ok(Self {
            lu_mem: alloc(lu_req)?,
            solve_mem: alloc(solve_req)?,
            symbolic,
            numeric: NumericLu::new(),
        })
    }

    /// The numeric factorisation of the matrix with `pattern` and `values`.
    pub(super) fn factorise(
        &mut self,
        pattern: &SparsePattern,
        values: &[f64],
    ) -> Result<(), NewtonError> {
        let a = SparseColMatRef::new(pattern.symbolic(), values);
        self.symbolic
            .factorize_numeric_lu(
                &mut self.numeric,
                a,
                Par::Seq,
                MemStack::new(&mut self.lu_mem),
                Default::default(),
            )
            .map_err(|e| NewtonError::Singular {
                detail: format!("LU factorisation failed: {e:?}"),
            })?;
        Ok(())
    }

    /// Overwrites `rhs` (length n) with the solution, after
    /// [`Lu::factorise`].
    pub(super) fn solve_in_place(&mut self, rhs: &mut [f64]) {
        let n = rhs.len();
        let lu = LuRef::new_unchecked(&self.symbolic, &self.numeric);
        let rhs = MatMut::from_column_major_slice_mut(rhs, n, 1);
        lu.solve_in_place_with_conj(Conj::No, rhs, Par::Seq, MemStack::new(&mut self.solve_mem));
    }
}
