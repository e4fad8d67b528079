//! The force pass in blocks: gather → compute → scatter.
//!
//! The common case of the bonded linear law (an intact bond that does not
//! break, a frictional contact that stays, a pair that stays apart) is
//! branch-free arithmetic on per-pair arrays, which the compiler vectorises
//! (with AVX2 where the CPU has it, chosen at run time). Everything else —
//! a contact that forms, a bond that breaks — is flagged and done by the
//! scalar law ([`crate::laws::ContactLaw::update`]) in the scatter phase.
//! Both paths do the same IEEE operations in the same order (no fused
//! multiply-add), so results do not depend on which path or CPU ran them.

use crate::contacts::PairState;
use crate::laws::{BondedLinear, ContactLaw, Event, Kinematics, PairForce};

/// Pairs per block: the block's scratch (≈ 20 arrays) stays in L1.
pub const BLOCK: usize = 128;

/// Kinematics of one disk packed for the force pass (one cache line).
#[derive(Debug, Clone, Copy, Default)]
#[repr(C, align(64))]
pub(crate) struct Body {
    pub x: f64,
    pub y: f64,
    pub vx: f64,
    pub vy: f64,
    /// Fluctuating angular velocity (the affine spin is added per pair).
    pub w: f64,
    pub r: f64,
    /// 1/m and 1/I, for the integration.
    pub inv_m: f64,
    pub inv_i: f64,
}

/// Outcome codes of the compute phase.
const NOTHING: u8 = 0;
const FORCE: u8 = 1;
const SCALAR: u8 = 2;
const REMOVE: u8 = 3;

/// Per-block scratch.
#[derive(Debug)]
pub(crate) struct Block {
    lx: [f64; BLOCK],
    ly: [f64; BLOCK],
    dvx: [f64; BLOCK],
    dvy: [f64; BLOCK],
    wi: [f64; BLOCK],
    wj: [f64; BLOCK],
    ri: [f64; BLOCK],
    rj: [f64; BLOCK],
    st: [u8; BLOCK],
    // outputs
    delta: [f64; BLOCK],
    dut: [f64; BLOCK],
    nx: [f64; BLOCK],
    ny: [f64; BLOCK],
    fnv: [f64; BLOCK],
    fsv: [f64; BLOCK],
    code: [u8; BLOCK],
}

impl Default for Block {
    fn default() -> Self {
        Block {
            lx: [0.0; BLOCK],
            ly: [0.0; BLOCK],
            dvx: [0.0; BLOCK],
            dvy: [0.0; BLOCK],
            wi: [0.0; BLOCK],
            wj: [0.0; BLOCK],
            ri: [0.0; BLOCK],
            rj: [0.0; BLOCK],
            st: [0; BLOCK],
            delta: [0.0; BLOCK],
            dut: [0.0; BLOCK],
            nx: [0.0; BLOCK],
            ny: [0.0; BLOCK],
            fnv: [0.0; BLOCK],
            fsv: [0.0; BLOCK],
            code: [0; BLOCK],
        }
    }
}

/// Read-only inputs of the compute phase for one block.
pub(crate) struct Consts {
    pub l: [f64; 4],
    /// Affine spin ½(L_yx − L_xy).
    pub spin: f64,
    pub dt: f64,
    pub tan_phi: f64,
}

/// The block's slices of the pair arrays read by the compute phase.
#[derive(Clone, Copy)]
struct PairIn<'a> {
    kn: &'a [f64],
    kt: &'a [f64],
    an: &'a [f64],
    at: &'a [f64],
    fs0: &'a [f64],
}

/// Compute phase over `m` pairs of a block.
#[inline(always)]
fn compute_body(b: &mut Block, m: usize, c: &Consts, pin: PairIn<'_>) {
    let PairIn {
        kn,
        kt,
        an,
        at,
        fs0,
    } = pin;
    let [l00, l01, l10, l11] = c.l;
    let (dt, tan_phi) = (c.dt, c.tan_phi);
    let (kn, kt, an, at, fs0) = (&kn[..m], &kt[..m], &an[..m], &at[..m], &fs0[..m]);
    for q in 0..m {
        let lx = b.lx[q];
        let ly = b.ly[q];
        let d2 = lx * lx + ly * ly;
        let rs = b.ri[q] + b.rj[q];
        let d = d2.sqrt();
        let inv = 1.0 / d;
        let nx = lx * inv;
        let ny = ly * inv;
        let delta = rs - d;
        let ai = b.ri[q] - 0.5 * delta;
        let aj = b.rj[q] - 0.5 * delta;
        let vx = l00 * lx + l01 * ly + b.dvx[q];
        let vy = l10 * lx + l11 * ly + b.dvy[q];
        let vt = -ny * vx + nx * vy - aj * b.wj[q] - ai * b.wi[q];
        let dut = vt * dt;
        let f_n = kn[q] * delta;
        let trial = fs0[q] - kt[q] * dut;
        let fmax = f_n * tan_phi;
        let fric = trial.min(fmax).max(-fmax);
        let limit = (at[q] + f_n * tan_phi).max(0.0);
        let st = b.st[q];
        let open = st == PairState::Open as u8;
        let bonded = st == PairState::Bonded as u8;
        let apart = d2 >= rs * rs;
        // The law's break tests negated (NaN-free inputs): −F_n ≤ a_n and |F_t| ≤ limit.
        let bond_ok = -f_n <= an[q] && trial.abs() <= limit;
        let code = if open {
            if apart { NOTHING } else { SCALAR }
        } else if bonded {
            if bond_ok { FORCE } else { SCALAR }
        } else if delta <= 0.0 {
            REMOVE
        } else {
            FORCE
        };
        b.code[q] = code;
        b.delta[q] = delta;
        b.dut[q] = dut;
        b.nx[q] = nx;
        b.ny[q] = ny;
        b.fnv[q] = f_n;
        b.fsv[q] = if bonded { trial } else { fric };
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn compute_avx2(b: &mut Block, m: usize, c: &Consts, pin: PairIn<'_>) {
    compute_body(b, m, c, pin)
}

fn compute_base(b: &mut Block, m: usize, c: &Consts, pin: PairIn<'_>) {
    compute_body(b, m, c, pin)
}

/// Whether the CPU runs the AVX2 compute phase (detected once).
pub(crate) fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Mutable views of the pair arrays the pass updates.
pub(crate) struct PairsMut<'a> {
    pub i: &'a [u32],
    pub j: &'a [u32],
    pub k: &'a [[i32; 2]],
    pub kn: &'a [f64],
    pub kt: &'a [f64],
    pub an: &'a [f64],
    pub at: &'a [f64],
    pub state: &'a mut [PairState],
    pub fnv: &'a mut [f64],
    pub fsv: &'a mut [f64],
}

/// The whole force pass. `h` is H row-major, `acc` receives force (x, y)
/// and torque per disk; returns the bonds broken (tension, shear).
pub(crate) fn force_pass(
    block: &mut Block,
    body: &[Body],
    acc: &mut [[f64; 4]],
    pairs: PairsMut<'_>,
    h: [f64; 4],
    c: &Consts,
    avx2: bool,
) -> (u64, u64) {
    let [h00, h01, h10, h11] = h;
    let law = BondedLinear { tan_phi: c.tan_phi };
    let PairsMut {
        i: pi,
        j: pj,
        k: pk,
        kn,
        kt,
        an,
        at,
        state,
        fnv,
        fsv,
    } = pairs;
    let np = pi.len();
    let (mut tension, mut shear) = (0u64, 0u64);
    let mut base = 0;
    while base < np {
        let m = BLOCK.min(np - base);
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
            block.st[q] = state[p] as u8;
        }
        // Compute.
        let r = base..base + m;
        let pin = PairIn {
            kn: &kn[r.clone()],
            kt: &kt[r.clone()],
            an: &an[r.clone()],
            at: &at[r.clone()],
            fs0: &fsv[r],
        };
        #[cfg(target_arch = "x86_64")]
        if avx2 {
            // SAFETY: `avx2` is true only when the CPU reports AVX2 (has_avx2).
            unsafe { compute_avx2(block, m, c, pin) }
        } else {
            compute_base(block, m, c, pin)
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            let _ = avx2;
            compute_base(block, m, c, pin)
        }
        // Scatter (and the rare cases, by the scalar law).
        for q in 0..m {
            let p = base + q;
            let (f_n, f_s) = match block.code[q] {
                NOTHING => continue,
                REMOVE => {
                    state[p] = PairState::Open;
                    fsv[p] = 0.0;
                    fnv[p] = 0.0;
                    continue;
                }
                FORCE => {
                    fsv[p] = block.fsv[q];
                    fnv[p] = block.fnv[q];
                    (block.fnv[q], block.fsv[q])
                }
                _ => {
                    if state[p] == PairState::Open {
                        // A new contact: frictional, no shear history.
                        state[p] = PairState::Frictional;
                        fsv[p] = 0.0;
                    }
                    let kin = Kinematics {
                        delta: block.delta[q],
                        dut: block.dut[q],
                    };
                    let (f_n, ev) = law.update(
                        kin,
                        PairForce {
                            kn: kn[p],
                            kt: kt[p],
                            an: an[p],
                            at: at[p],
                            state: &mut state[p],
                            fs: &mut fsv[p],
                        },
                    );
                    match ev {
                        Event::BrokeTension => tension += 1,
                        Event::BrokeShear => shear += 1,
                        Event::None => {}
                    }
                    if state[p] == PairState::Open {
                        fnv[p] = 0.0;
                        continue;
                    }
                    fnv[p] = f_n;
                    (f_n, fsv[p])
                }
            };
            let (nx, ny) = (block.nx[q], block.ny[q]);
            let delta = block.delta[q];
            let (i, j) = (pi[p] as usize, pj[p] as usize);
            let ai = body[i].r - 0.5 * delta;
            let aj = body[j].r - 0.5 * delta;
            // Force on j: F_n n + F_s t with t = (−n_y, n_x).
            let fx = f_n * nx - f_s * ny;
            let fy = f_n * ny + f_s * nx;
            let ci = &mut acc[i];
            ci[0] -= fx;
            ci[1] -= fy;
            ci[2] -= ai * f_s;
            let cj = &mut acc[j];
            cj[0] += fx;
            cj[1] += fy;
            cj[2] -= aj * f_s;
        }
        base += m;
    }
    (tension, shear)
}
