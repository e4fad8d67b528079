//! The portable force pass, one pair per lane (`f64`), in blocks: gather
//! the kinematics, compute [`super::pair`] for every pair of the block,
//! then scatter the forces in pair order, doing each rare pair with the
//! scalar law on the way ([`rare`]: the one place rare events are handled,
//! for every path).

use super::{BLOCK, Block, Body, Consts, Gathered, PairOut, PairsMut, kinematics, pair};
use crate::contacts::PairState;
use crate::laws::{ContactLaw, Event, Kinematics, LanePair, PairForce};

/// The portable force pass over pairs `lo..hi`. Also serves the SIMD
/// passes for their tails (and AVX-512 for its groups with a rare pair).
#[allow(clippy::too_many_arguments)]
pub(crate) fn range<W: ContactLaw>(
    law: &W,
    block: &mut Block,
    body: &[Body],
    acc: &mut [[f64; 4]],
    pairs: &mut PairsMut<'_>,
    h: [f64; 4],
    c: &Consts,
    lo: usize,
    hi: usize,
) -> (u64, u64) {
    let [h00, h01, h10, h11] = h;
    let (pi, pj, pk) = (pairs.i, pairs.j, pairs.k);
    let (mut tension, mut shear) = (0u64, 0u64);
    let mut base = lo;
    while base < hi {
        let m = BLOCK.min(hi - base);
        // Gather.
        for q in 0..m {
            let p = base + q;
            let (i, j) = (pi[p] as usize, pj[p] as usize);
            let (bi, bj) = (&body[i], &body[j]);
            let (kx, ky) = (pk[p][0] as f64, pk[p][1] as f64);
            block.lx[q] = bj.x + h00 * kx + h01 * ky - bi.x;
            block.ly[q] = bj.y + h10 * kx + h11 * ky - bi.y;
            block.dvx[q] = bj.vx - bi.vx;
            block.dvy[q] = bj.vy - bi.vy;
            block.wi[q] = bi.w + c.spin;
            block.wj[q] = bj.w + c.spin;
            block.ri[q] = bi.r;
            block.rj[q] = bj.r;
        }
        compute(law, block, pairs, c, base, m);
        let (t, s) = scatter(law, block, acc, pairs, c, base, 0, m);
        tension += t;
        shear += s;
        base += m;
    }
    (tension, shear)
}

/// The scatter phase of a block's computed pairs, entries `q0..q0 + m`
/// (pairs `p0..p0 + m`), in pair order: each rare pair by the scalar law
/// ([`rare`]), the others from the block's outputs. The SIMD passes use it
/// for a group with a rare pair, with the outputs of their own lanes.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn scatter<W: ContactLaw>(
    law: &W,
    block: &Block,
    acc: &mut [[f64; 4]],
    pairs: &mut PairsMut<'_>,
    c: &Consts,
    p0: usize,
    q0: usize,
    m: usize,
) -> (u64, u64) {
    let (pi, pj) = (pairs.i, pairs.j);
    let (mut tension, mut shear) = (0u64, 0u64);
    for q in q0..q0 + m {
        let p = p0 + (q - q0);
        let (i, j) = (pi[p] as usize, pj[p] as usize);
        let (fx, fy, ti, tj) = if block.rare[q] {
            let (kin, _, _, ai, aj) = kinematics(c.l, c.dt, &gathered(block, q));
            let (f, ev) = rare(law, &kin, pairs, p, ai, aj);
            match ev {
                Event::BrokeTension => tension += 1,
                Event::BrokeShear => shear += 1,
                Event::None => {}
            }
            let Some([fx, fy, ti, tj]) = f else {
                continue;
            };
            (fx, fy, ti, tj)
        } else {
            if pairs.state[p] == PairState::Open {
                continue;
            }
            pairs.fsv[p] = block.fsv[q];
            pairs.fnv[p] = block.fnv[q];
            if W::BOND_STATE {
                pairs.bond[p] = block.bond[q];
            }
            (block.fx[q], block.fy[q], block.ti[q], block.tj[q])
        };
        let ci = &mut acc[i];
        ci[0] -= fx;
        ci[1] -= fy;
        ci[2] -= ti;
        let cj = &mut acc[j];
        cj[0] += fx;
        cj[1] += fy;
        cj[2] += tj;
    }
    (tension, shear)
}

/// The gathered kinematics of pair `q` of the block.
#[inline(always)]
fn gathered(b: &Block, q: usize) -> Gathered<f64> {
    Gathered {
        lx: b.lx[q],
        ly: b.ly[q],
        dvx: b.dvx[q],
        dvy: b.dvy[q],
        wi: b.wi[q],
        wj: b.wj[q],
        ri: b.ri[q],
        rj: b.rj[q],
    }
}

/// The compute phase over the `m` pairs of the block starting at `base`.
#[inline(always)]
fn compute<W: ContactLaw>(
    law: &W,
    b: &mut Block,
    pairs: &PairsMut<'_>,
    c: &Consts,
    base: usize,
    m: usize,
) {
    let r = base..base + m;
    let (kn, kt, an, at) = (
        &pairs.kn[r.clone()],
        &pairs.kt[r.clone()],
        &pairs.an[r.clone()],
        &pairs.at[r.clone()],
    );
    let (fs0, fn0, st) = (
        &pairs.fsv[r.clone()],
        &pairs.fnv[r.clone()],
        &pairs.state[r],
    );
    let l = c.l;
    for q in 0..m {
        let g = gathered(b, q);
        let s = st[q];
        let p = LanePair {
            kn: kn[q],
            kt: kt[q],
            an: an[q],
            at: at[q],
            fs0: fs0[q],
            fn0: fn0[q],
            bond: if W::BOND_STATE {
                pairs.bond[base + q]
            } else {
                [0.0; 4]
            },
            open: s == PairState::Open,
            bonded: s == PairState::Bonded,
            frictional: s == PairState::Frictional,
        };
        let o: PairOut<f64> = pair(law, l, c.dt, &g, &p);
        b.rare[q] = o.rare;
        if W::BOND_STATE {
            b.bond[q] = o.bond_store;
        }
        b.fnv[q] = o.fn_store;
        b.fsv[q] = o.fs_store;
        b.fx[q] = o.fx;
        b.fy[q] = o.fy;
        b.ti[q] = o.ti;
        b.tj[q] = o.tj;
    }
}

/// The rare-event update of pair `p` by the scalar law: a contact that
/// forms starts frictional with no shear history, then the law updates
/// it. Returns the forces to scatter (force on j, torque lost by i, torque
/// on j; `None` when the contact is removed) and what happened.
#[allow(clippy::too_many_arguments)]
#[inline(never)]
fn rare<W: ContactLaw>(
    law: &W,
    kin: &Kinematics,
    pairs: &mut PairsMut<'_>,
    p: usize,
    ai: f64,
    aj: f64,
) -> (Option<[f64; 4]>, Event) {
    if pairs.state[p] == PairState::Open {
        pairs.state[p] = PairState::Frictional;
        pairs.fsv[p] = 0.0;
        pairs.bond[p] = [0.0; 4];
    }
    let (f_n, ev) = law.update(
        kin,
        PairForce {
            kn: pairs.kn[p],
            kt: pairs.kt[p],
            an: pairs.an[p],
            at: pairs.at[p],
            state: &mut pairs.state[p],
            fs: &mut pairs.fsv[p],
            bond: &mut pairs.bond[p],
        },
    );
    if pairs.state[p] == PairState::Open {
        pairs.fnv[p] = 0.0;
        return (None, ev);
    }
    // The law's moment on j: +M on j, −M on i.
    let m = if W::BOND_STATE { pairs.bond[p][3] } else { 0.0 };
    pairs.fnv[p] = f_n;
    let f_s = pairs.fsv[p];
    let (fx, fy) = super::force_on_j(f_n, f_s, kin.nx, kin.ny);
    let (ti, tj) = (ai * f_s, -(aj * f_s));
    if W::BOND_STATE {
        return (Some([fx, fy, ti + m, tj + m]), ev);
    }
    (Some([fx, fy, ti, tj]), ev)
}
