//! Property tests of frame algebra: composition, inverses, ZYX angles, rotation log.

use nalgebra::Vector3;
use proptest::prelude::*;
use trical_core::Frame;
use trical_core::frame::{rot_x, rot_y, rot_z, rotation_angle, rotation_log};

fn frame() -> impl Strategy<Value = Frame> {
    (
        prop::array::uniform3(-1000.0f64..1000.0),
        -3.1f64..3.1,
        -1.5f64..1.5,
        -3.1f64..3.1,
    )
        .prop_map(|(p, a, b, c)| Frame::from_xyz_zyx(p, [a, b, c]))
}

fn close(a: &Frame, b: &Frame) -> bool {
    (a.r - b.r).norm() < 1e-12 && (a.p - b.p).norm() < 1e-9
}

proptest! {
    #[test]
    fn composition_is_associative(a in frame(), b in frame(), c in frame()) {
        prop_assert!(close(&((a * b) * c), &(a * (b * c))));
    }

    #[test]
    fn inverse_undoes(a in frame(), x in prop::array::uniform3(-1000.0f64..1000.0)) {
        prop_assert!(close(&(a * a.inverse()), &Frame::IDENTITY));
        prop_assert!(close(&(a.inverse() * a), &Frame::IDENTITY));
        let v = Vector3::from(x);
        let back = a.inverse().transform_point(&a.transform_point(&v));
        prop_assert!((back - v).norm() < 1e-9);
    }

    #[test]
    fn inverse_of_product_is_reversed_product(a in frame(), b in frame()) {
        prop_assert!(close(&(a * b).inverse(), &(b.inverse() * a.inverse())));
    }

    #[test]
    fn zyx_is_tr_rz_ry_rx(p in prop::array::uniform3(-1000.0f64..1000.0),
                          a in -3.1f64..3.1, b in -1.5f64..1.5, c in -3.1f64..3.1) {
        let f = Frame::from_xyz_zyx(p, [a, b, c]);
        let expect = Frame::translation(p[0], p[1], p[2])
            * Frame::rotation(rot_z(a)) * Frame::rotation(rot_y(b)) * Frame::rotation(rot_x(c));
        prop_assert!(close(&f, &expect));
        let back = f.zyx();
        prop_assert!((back[0] - a).abs() < 1e-9 && (back[1] - b).abs() < 1e-9 && (back[2] - c).abs() < 1e-9);
    }

    #[test]
    fn rows_round_trip(a in frame()) {
        prop_assert_eq!(Frame::from_rows(&a.to_rows()), a);
    }

    #[test]
    fn rotation_log_inverts_the_exponential(axis in prop::array::uniform3(-1.0f64..1.0), angle in 0.0f64..3.1) {
        let k = Vector3::from(axis);
        prop_assume!(k.norm() > 1e-3);
        let k = k / k.norm();
        let r = nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(k), angle).into_inner();
        let w = rotation_log(&r);
        prop_assert!((w - k * angle).norm() < 1e-9, "{w} vs {}", k * angle);
        prop_assert!((rotation_angle(&r) - angle).abs() < 1e-9);
    }
}

#[test]
fn rotation_log_near_pi_and_zero() {
    let r = rot_z(std::f64::consts::PI);
    assert!((rotation_angle(&r) - std::f64::consts::PI).abs() < 1e-12);
    let tiny = rot_x(1e-10);
    assert!((rotation_log(&tiny) - Vector3::new(1e-10, 0.0, 0.0)).norm() < 1e-20);
}
