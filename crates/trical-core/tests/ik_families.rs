//! The spherical-wrist family written with α2 = 180°: the same arm as the KR6 with joint 3
//! counted the other way, solved in closed form with the same configurations.

use crate::common;

use std::f64::consts::{PI, TAU};

use trical_core::ik::Family;
use trical_core::{Chain, CoreError, Link, Workspace};

fn same_mod_turn(a: f64, b: f64) -> bool {
    let d = (a - b).rem_euclid(TAU);
    d.min(TAU - d) < 1e-8
}

/// The KR6 with Rx(180°) before joint 3: Rx(π) Tx(a) Rz(θ) Tz(d) Rx(α) = Tx(a) Rz(−θ)
/// Tz(−d) Rx(α + π), so α2 = π, d3 → −d3, α3 → α3 − π and θ3 → −θ3 (q3 and its offset
/// and limits negated) is the same arm.
fn kr6_mirrored() -> (Chain, Chain) {
    let kr = Chain::new(&common::nominal());
    let mut m = kr;
    let l2 = kr.links[2];
    let mut n2 = Link::new(PI, l2.a, 0.0, -l2.d + 25.0);
    n2.offset = -l2.offset;
    m.links[2] = n2;
    let l3 = kr.links[3];
    let mut n3 = Link::new(l3.alpha - PI, l3.a, 0.0, l3.d);
    n3.offset = l3.offset;
    m.links[3] = n3;
    m.limits[2] = [-kr.limits[2][1], -kr.limits[2][0]];
    // A lateral offset d3 too (+25 mm on the mirrored side is −25 on the original one).
    let mut kr = kr;
    let mut k2 = Link::new(0.0, l2.a, 0.0, l2.d - 25.0);
    k2.offset = l2.offset;
    kr.links[2] = k2;
    (kr, m)
}

#[test]
fn alpha2_of_180_degrees_is_the_same_arm_and_solved_in_closed_form() {
    let (kr, m) = kr6_mirrored();
    assert!(matches!(m.family(), Some(Family::SphericalWrist)));
    let mirror = |q: &[f64; 6]| {
        let mut q = *q;
        q[2] = -q[2];
        q
    };
    let mut ws = Workspace::new();
    let mut rng = common::rng(30);
    let mut checked = 0;
    while checked < 500 {
        let q = common::random_q(&kr, &mut rng, 0.02);
        if q[4].abs() < 0.02 {
            continue;
        }
        let target = kr.fk(&q, &mut ws);
        // Independent of the solver: FK of the two tables agree.
        let (dp, dr) = m.tcp(&mirror(&q)).distance(&target);
        assert!(dp < 1e-9 && dr < 1e-12, "{dp} {dr}");
        let sols = match m.ik_analytic(&target) {
            Ok(s) => s,
            Err(CoreError::Singular { .. }) => continue,
            Err(e) => panic!("q {q:?}: {e}"),
        };
        let orig = kr.ik_analytic(&target).unwrap();
        assert_eq!(sols.len(), orig.len());
        for s in sols.iter() {
            let (dp, dr) = m.fk(&s.q, &mut ws).distance(&target);
            assert!(dp < 1e-9 && dr < 1e-10, "{dp} {dr}");
            assert_eq!(m.configuration(&s.q).unwrap(), s.config);
            // The same configuration, the same joints (q3 mirrored), as the original arm.
            let o = orig.with_config(s.config).unwrap();
            assert!(
                mirror(&o.q)
                    .iter()
                    .zip(&s.q)
                    .all(|(a, b)| same_mod_turn(*a, *b))
            );
        }
        let c = m.configuration(&mirror(&q)).unwrap();
        assert_eq!(c, kr.configuration(&q).unwrap());
        let s = sols.with_config(c).unwrap();
        assert!(
            s.q.iter()
                .zip(&mirror(&q))
                .all(|(a, b)| same_mod_turn(*a, *b))
        );
        checked += 1;
    }
}

#[test]
fn any_first_link_is_absorbed_by_the_base() {
    // Rx(α0) Tx(a0) Ry(β0) precede joint 1 and never constrain the IK: the KR6 and a UR5e
    // with a skewed first link are still solved in closed form.
    let kr = Chain::new(&common::nominal());
    let mut ur = kr;
    let alpha = [0.0f64, 90.0, 0.0, 0.0, 90.0, -90.0];
    let a = [0.0, 0.0, -425.0, -392.2, 0.0, 0.0];
    let d = [162.5, 0.0, 0.0, 133.3, 99.7, 99.6];
    for i in 0..6 {
        ur.links[i] = Link::new(alpha[i].to_radians(), a[i], 0.0, d[i]);
    }
    ur.limits = [[-TAU, TAU]; 6];
    ur.has_compliance = false;
    let mut ws = Workspace::new();
    for (name, mut c, family) in [("KR6", kr, "spherical"), ("UR5e", ur, "ur")] {
        let l0 = c.links[0];
        let mut n = Link::new(0.65, 12.0, 0.1, l0.d);
        n.offset = 0.3;
        c.links[0] = n;
        assert!(c.is_analytic(), "{name}");
        assert_eq!(
            matches!(c.family(), Some(Family::Ur)),
            family == "ur",
            "{name}"
        );
        let mut rng = common::rng(31);
        let mut checked = 0;
        for _ in 0..400 {
            let q = common::random_q(&c, &mut rng, 0.02);
            let th = |i: usize| q[i] + c.links[i].offset;
            if th(4).sin().abs() < 0.02 || th(2).sin().abs() < 0.02 {
                continue;
            }
            let target = c.fk(&q, &mut ws);
            let Ok(sols) = c.ik_analytic(&target) else {
                continue;
            };
            for s in sols.iter() {
                let (dp, dr) = c.fk(&s.q, &mut ws).distance(&target);
                assert!(dp < 1e-9 && dr < 1e-10, "{name} {dp} {dr}");
            }
            if sols
                .iter()
                .any(|s| s.q.iter().zip(&q).all(|(a, b)| same_mod_turn(*a, *b)))
            {
                checked += 1;
            }
        }
        assert!(checked > 300, "{name}: {checked}");
    }
}
