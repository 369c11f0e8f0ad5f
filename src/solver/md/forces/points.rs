//! The force loop of one chunk of the force pass: each contact point's spring carried
//! over from the previous contact set, its force from `law::md`, the force and torques
//! added to the two bodies in key order (a body of a later chunk through the halo, a
//! wall through its reaction). In the AVX2 and AVX-512 instances the forces are taken
//! four points at a time (`lanes`) into a buffer, then summed in a second loop.
//!
//! It does not find the points (the chunks' geometry loops in the parent do) or
//! integrate (`update`).

use super::{Coefs, Halo, Load, Pass, PointForce, Sink, Totals};
use crate::contact::{ContactPoint, PointState};
use crate::law::md::{Tangential, normal_force, tangential_force};
use crate::math::{Real, Vec2, cross, cross_scalar, perp};
use crate::world::{Bodies, Side, is_wall};

/// The previous contact set (in key order), walked forward by a cursor for the springs
/// to carry over; both slices cut to one length.
pub(super) struct Carry<'a> {
    points: &'a [ContactPoint],
    state: &'a [PointState],
    cursor: usize,
}

impl<'a> Carry<'a> {
    /// The walk of the chunk whose first body is `lo`, from the first old point of a
    /// body `>= lo`.
    fn new(pass: &Pass<'a>, lo: usize) -> Carry<'a> {
        let points = pass.old_points;
        Carry {
            points,
            state: &pass.old_state[..points.len()],
            cursor: points.partition_point(|p| (p.a as usize) < lo),
        }
    }

    /// The state of the point with `key`, one step older, if the previous set has it;
    /// else a new one. Keys must come in increasing order.
    #[inline(always)]
    fn take(&mut self, key: u64) -> PointState {
        while self.cursor < self.points.len() && self.points[self.cursor].key < key {
            self.cursor += 1;
        }
        if self.cursor < self.points.len() && self.points[self.cursor].key == key {
            let s = &self.state[self.cursor];
            // Keys are unique: the next point's state lies further on.
            self.cursor += 1;
            // Field by field: a copy of the whole struct also copies its padding.
            PointState {
                normal_impulse: s.normal_impulse,
                tangent_impulse: s.tangent_impulse,
                tangent_spring: s.tangent_spring,
                age: s.age.saturating_add(1),
            }
        } else {
            PointState::default()
        }
    }
}

/// The force loop of a chunk (bodies `lo..lo + load.len()`), shared by both kinds:
/// the chunk's forces zeroed, then each point written since `first` — its state
/// carried over from the previous set, its force from that state and its dashpot, the
/// new state written — added to its bodies in key order; a
/// contact reaching into a later chunk kept in the halo, a wall's reaction summed.
/// With `LANES` (the AVX2 and AVX-512 instances) in two loops: the forces into a
/// buffer, four points at a time where they fit ([`super::lanes::point_forces`]), then the
/// sums, the same sums in the same order.
#[inline(always)]
pub(super) fn chunk_forces<const FRICTION: bool, const ROTATE: bool, const LANES: bool>(
    pass: &Pass,
    lo: usize,
    load: &mut [Load],
    sink: &mut Sink,
    first: usize,
    max_overlap: Real,
) -> Totals {
    let mut totals = Totals {
        reaction: [0.0; 4],
        max_overlap,
    };
    load.fill(Load::default());
    let points = &sink.points[first..];
    let m = points.len();
    // The states so far match the points before `first`, one each.
    let state_len = sink.state.len();
    debug_assert_eq!(state_len, first);
    sink.state.reserve(m);
    let state = &mut sink.state.spare_capacity_mut()[..m];
    let cn = &sink.cn[..m];
    let halo = &mut *sink.halo;
    let mut carry = Carry::new(pass, lo);
    let bodies = Kinematics::of(pass.bodies);
    let coefs = pass.coefs;
    // The points before `i` are done (all of them, by the lanes' two loops).
    #[cfg_attr(not(target_arch = "x86_64"), allow(unused_mut))]
    let mut i = 0;
    #[cfg(target_arch = "x86_64")]
    if LANES {
        // Two loops: each point's force into a buffer (four at a time where they fit),
        // then the forces added to the bodies in key order, so that the force law
        // never waits on a body's running sum.
        let friction = FRICTION && coefs.mu_particle > 0.0;
        sink.force.clear();
        sink.force.reserve(m);
        let force = &mut sink.force.spare_capacity_mut()[..m];
        while i + 4 <= m {
            let group: &[ContactPoint; 4] = points[i..i + 4].try_into().unwrap();
            if !group.iter().all(|p| !is_wall(p.b) && -p.gap > 0.0) {
                // A wall point or one not overlapping: the scalar law for all four.
                for q in i..i + 4 {
                    scalar::<FRICTION, ROTATE>(
                        q, points, cn, &mut carry, &bodies, &coefs, force, state,
                    );
                }
                i += 4;
                continue;
            }
            // In key order (an array's `map` is not inlined here).
            let s = [
                carry.take(group[0].key),
                carry.take(group[1].key),
                carry.take(group[2].key),
                carry.take(group[3].key),
            ];
            let cn4: &[Real; 4] = cn[i..i + 4].try_into().unwrap();
            let out: &mut [std::mem::MaybeUninit<PointForce>; 4] =
                (&mut force[i..i + 4]).try_into().unwrap();
            // SAFETY: `LANES` is set only by the instances for AVX2 and AVX-512, which
            // run where the CPU has AVX2.
            let four = unsafe {
                super::lanes::point_forces::<ROTATE>(
                    group,
                    [0, 1, 2, 3].map(|q| s[q].tangent_spring),
                    cn4,
                    &bodies,
                    &coefs,
                    friction,
                    out,
                )
            };
            for q in 0..4 {
                state[i + q].write(PointState {
                    normal_impulse: four.normal_impulse[q],
                    tangent_impulse: four.tangent_impulse[q],
                    tangent_spring: four.spring[q],
                    age: s[q].age,
                });
            }
            i += 4;
        }
        for q in i..m {
            scalar::<FRICTION, ROTATE>(q, points, cn, &mut carry, &bodies, &coefs, force, state);
        }
        // SAFETY: the loops above wrote the first `m` forces.
        unsafe { sink.force.set_len(m) };
        for (p, f) in points.iter().zip(sink.force.iter()) {
            add::<ROTATE>(p, *f, load, lo, &mut totals, halo);
        }
        i = m;
    }
    for ((p, s_out), &cn) in points[i..]
        .iter()
        .zip(state[i..].iter_mut())
        .zip(cn[i..].iter())
    {
        let mut s = carry.take(p.key);
        let f = point_force::<FRICTION, ROTATE>(p, &mut s, &bodies, &coefs, cn);
        s_out.write(s);
        add::<ROTATE>(p, f, load, lo, &mut totals, halo);
    }
    // SAFETY: the loops wrote one state per point, the `m` elements reserved beyond
    // `state_len`.
    unsafe { sink.state.set_len(state_len + m) };
    totals
}

/// Point `q` through the scalar law, its force and new state written (the points that
/// do not fit the lanes).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn scalar<const FRICTION: bool, const ROTATE: bool>(
    q: usize,
    points: &[ContactPoint],
    cn: &[Real],
    carry: &mut Carry,
    bodies: &Kinematics,
    coefs: &Coefs,
    force: &mut [std::mem::MaybeUninit<PointForce>],
    state: &mut [std::mem::MaybeUninit<PointState>],
) {
    let mut s = carry.take(points[q].key);
    force[q].write(point_force::<FRICTION, ROTATE>(
        &points[q], &mut s, bodies, coefs, cn[q],
    ));
    state[q].write(s);
}

/// Adds the force of point `p` to its bodies in the chunk's `load` (bodies from `lo`),
/// to the halo for a body of a later chunk, or to a wall's reaction. A function, not
/// a closure: a closure was not always inlined into the AVX2 and AVX-512 instances.
#[inline(always)]
fn add<const ROTATE: bool>(
    p: &ContactPoint,
    f: PointForce,
    load: &mut [Load],
    lo: usize,
    totals: &mut Totals,
    halo: &mut Vec<Halo>,
) {
    let la = &mut load[p.a as usize - lo];
    la.force -= f.force;
    if ROTATE {
        la.torque += f.torque_a;
    }
    if is_wall(p.b) {
        let side = Side::of(p.b);
        totals.reaction[side as usize] += f.force[side.axis()];
    } else if let Some(lb) = load.get_mut((p.b as usize).wrapping_sub(lo)) {
        // One comparison: a body below `lo` wraps around to a large index.
        lb.force += f.force;
        if ROTATE {
            lb.torque += f.torque_b;
        }
    } else {
        halo.push(Halo {
            body: p.b,
            force: f.force,
            torque: f.torque_b,
        });
    }
}

/// The bodies' positions and velocities, cut to one length (one index check covers
/// them all) and held in locals for the force loop.
pub(super) struct Kinematics<'a> {
    pub(super) position: &'a [Vec2],
    pub(super) velocity: &'a [Vec2],
    pub(super) spin: &'a [Real],
}

impl<'a> Kinematics<'a> {
    #[inline(always)]
    pub(super) fn of(b: &'a Bodies) -> Kinematics<'a> {
        let n = b.position.len();
        Kinematics {
            position: &b.position[..n],
            velocity: &b.velocity[..n],
            spin: &b.spin[..n],
        }
    }
}

/// The force on `b` of one contact point (and the torques), updating its state; `cn`
/// is the pair's normal dashpot. `FRICTION`: friction is declared; `ROTATE`: bodies
/// spin (otherwise spins and torques are left out).
#[inline(always)]
fn point_force<const FRICTION: bool, const ROTATE: bool>(
    p: &ContactPoint,
    s: &mut PointState,
    bodies: &Kinematics,
    c: &Coefs,
    cn: Real,
) -> PointForce {
    let overlap = -p.gap;
    // Also a NaN gap (a non-finite body, which the step reports): no force, so that
    // `normal_force` below needs no test of its own.
    if overlap.is_nan() || overlap <= 0.0 {
        *s = PointState {
            age: s.age,
            ..PointState::default()
        };
        return PointForce::default();
    }
    let a = p.a as usize;
    let n = p.normal;
    let ra = p.point - bodies.position[a];
    let mut va = bodies.velocity[a];
    if ROTATE {
        va += cross_scalar(bodies.spin[a], ra);
    }
    let (vb, rb, mu) = if is_wall(p.b) {
        let side = Side::of(p.b);
        let mut vb = Vec2::zeros();
        vb[side.axis()] = c.wall_velocity[side as usize];
        (vb, Vec2::zeros(), c.mu_wall)
    } else {
        let b = p.b as usize;
        let rb = p.point - bodies.position[b];
        let mut vb = bodies.velocity[b];
        if ROTATE {
            vb += cross_scalar(bodies.spin[b], rb);
        }
        (vb, rb, c.mu_particle)
    };
    let vrel = vb - va;
    let fn_ = normal_force(overlap, -vrel.dot(&n), c.kn, cn);
    let mut force = n * fn_;
    let mut ft = 0.0;
    if FRICTION && mu > 0.0 {
        let t = perp(n);
        let law = Tangential {
            kt: c.kt,
            // 2ζ√(m* kt) = cn √(kt / kn).
            ct: cn * c.kt_over_kn_sqrt,
            mu,
        };
        ft = tangential_force(&mut s.tangent_spring, vrel.dot(&t), c.dt, fn_, law).0;
        force += t * ft;
    } else {
        s.tangent_spring = 0.0;
    }
    s.normal_impulse = fn_ * c.dt;
    s.tangent_impulse = ft * c.dt;
    if ROTATE {
        PointForce {
            force,
            torque_a: -cross(ra, force),
            torque_b: cross(rb, force),
        }
    } else {
        PointForce {
            force,
            torque_a: 0.0,
            torque_b: 0.0,
        }
    }
}
