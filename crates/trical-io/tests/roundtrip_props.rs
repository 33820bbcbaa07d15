//! Property tests of round trips (issue 12): KRL literals (print → parse → equal, through
//! both users of the one parser: KUKAVARPROXY values and `.src`/`.dat` files) and the
//! KUKAVARPROXY frame codec (encode → decode, whole and in arbitrary pieces).
//!
//! The reference for "equal" is the printer's documented precision (6 decimals: a value
//! comes back within half a unit of the last decimal, exactly when it has at most 6).

use proptest::prelude::*;
use trical_io::krl_file::{LiteralKind, find_literals, rewrite};
use trical_io::kvp::codec::{
    FrameBuffer, Mode, decode_reply, decode_request, encode_reply, encode_request,
};
use trical_io::kvp::krl::{
    DECIMALS, format_axis, format_e6pos, format_frame, format_number, parse_axis, parse_frame,
    parse_struct,
};

/// Half a unit of the printer's last decimal, plus the f64 rounding of the value itself.
fn within_print_precision(got: f64, want: f64) -> bool {
    let half_unit = 0.5 * 10f64.powi(-(DECIMALS as i32));
    (got - want).abs() <= half_unit * (1.0 + 1e-9) + want.abs() * f64::EPSILON
}

fn finite() -> impl Strategy<Value = f64> + Clone {
    prop_oneof![
        -1e4..1e4f64,
        -1e-5..1e-5f64,
        any::<f64>().prop_filter("finite", |v| v.is_finite()),
    ]
}

/// Values with at most 6 decimals: micro-units, as a controller stores them.
fn micro() -> impl Strategy<Value = f64> + Clone {
    (-1_000_000_000_000i64..1_000_000_000_000).prop_map(|m| m as f64 / 1e6)
}

fn six(s: impl Strategy<Value = f64> + Clone) -> impl Strategy<Value = [f64; 6]> {
    [s.clone(), s.clone(), s.clone(), s.clone(), s.clone(), s]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn krl_axis_frame_e6pos_print_parse(v in six(finite()), s in 0u8..8, t in 0u8..64) {
        let a = parse_axis(&format_axis(&v)).unwrap();
        let f = parse_frame(&format_frame(&v)).unwrap();
        let p = parse_frame(&format_e6pos(&v, s, t)).unwrap();
        for k in 0..6 {
            prop_assert!(within_print_precision(a[k], v[k]), "{} vs {}", a[k], v[k]);
            prop_assert!(within_print_precision(f[k], v[k]));
            prop_assert!(within_print_precision(p[k], v[k]));
        }
        // The other fields survive as text.
        let (ty, fields) = parse_struct(&format_e6pos(&v, s, t)).unwrap();
        prop_assert_eq!(ty.as_deref(), Some("E6POS"));
        prop_assert!(fields.contains(&("S".into(), s.to_string())));
        prop_assert!(fields.contains(&("T".into(), t.to_string())));
    }

    #[test]
    fn krl_values_with_six_decimals_come_back_exactly(v in six(micro())) {
        prop_assert_eq!(parse_axis(&format_axis(&v)).unwrap(), v);
        prop_assert_eq!(parse_frame(&format_frame(&v)).unwrap(), v);
        prop_assert_eq!(parse_frame(&format_e6pos(&v, 2, 10)).unwrap(), v);
    }

    /// A program's literals, printed by the one printer, are found and read back by the
    /// file parser, and a rewrite to other numbers reads back as those numbers.
    #[test]
    fn krl_file_literals_print_find_parse_rewrite(
        p in six(finite()), q in six(micro()), p2 in six(micro()), q2 in six(finite()),
    ) {
        let text = format!(
            "DEF t( )\r\nDECL E6POS XP={}\r\nDECL E6AXIS XA={} ; c\r\nDECL FRAME F={}\r\nEND\r\n",
            format_e6pos(&p, 2, 10).replacen("E6POS: ", "", 1),
            format_axis(&q),
            format_frame(&p),
        );
        let lits = find_literals(&text);
        prop_assert_eq!(lits.len(), 2);
        prop_assert_eq!((lits[0].kind, lits[0].line, lits[0].name.as_str()), (LiteralKind::Pose, 2, "XP"));
        prop_assert_eq!((lits[1].kind, lits[1].line, lits[1].name.as_str()), (LiteralKind::Axis, 3, "XA"));
        let rp = lits[0].numbers(&text).unwrap();
        for k in 0..6 {
            prop_assert!(within_print_precision(rp[k], p[k]));
        }
        prop_assert_eq!(lits[1].numbers(&text).unwrap(), q);
        let out = rewrite(&text, &lits, &[Some(p2), Some(q2)]);
        let lits2 = find_literals(&out);
        prop_assert_eq!(lits2.len(), 2);
        let np = lits2[0].numbers(&out).unwrap();
        let nq = lits2[1].numbers(&out).unwrap();
        for k in 0..6 {
            // Angles equal modulo 360° keep their old text (documented), so compare so.
            let d = if k >= 3 { (np[k] - p2[k]).rem_euclid(360.0) } else { (np[k] - p2[k]).abs() };
            prop_assert!(d.min((360.0 - d).abs()) <= 1e-6, "{} vs {}", np[k], p2[k]);
            prop_assert!(within_print_precision(nq[k], q2[k]) || (nq[k] - q2[k]).abs() <= 1e-9);
        }
        let tail = format!("DECL FRAME F={}\r\nEND\r\n", format_frame(&p));
        prop_assert!(out.ends_with(&tail));
    }

    #[test]
    fn kvp_requests_encode_decode(
        id in any::<u16>(), name in "[ -~]{0,40}|\\PC{0,20}", value in "\\PC{0,200}", write in any::<bool>(),
    ) {
        let mode = if write { Mode::Write } else { Mode::Read };
        let v = write.then_some(value.as_str());
        let f = encode_request(id, mode, &name, v).unwrap();
        let r = decode_request(&f).unwrap();
        prop_assert_eq!(r.id, id);
        prop_assert_eq!(r.mode, mode);
        prop_assert_eq!(&r.name, &name);
        prop_assert_eq!(r.value.as_deref(), v);
    }

    #[test]
    fn kvp_replies_encode_decode_in_pieces(
        replies in prop::collection::vec(
            (any::<u16>(), any::<u8>(), prop::collection::vec(any::<u8>(), 0..300), any::<bool>()),
            1..6,
        ),
        chunk in 1usize..40,
    ) {
        let mut stream = Vec::new();
        for (id, mode, value, ok) in &replies {
            let f = encode_reply(*id, *mode, value, *ok).unwrap();
            let r = decode_reply(&f).unwrap();
            prop_assert_eq!((r.id, r.mode, &r.value, r.ok), (*id, *mode, value, *ok));
            stream.extend_from_slice(&f);
        }
        let mut fb = FrameBuffer::default();
        let mut got = Vec::new();
        for piece in stream.chunks(chunk) {
            fb.extend(piece);
            while let Some(f) = fb.next_frame() {
                got.push(decode_reply(&f).unwrap());
            }
        }
        prop_assert_eq!(fb.pending(), 0);
        prop_assert_eq!(got.len(), replies.len());
        for (r, (id, mode, value, ok)) in got.iter().zip(&replies) {
            prop_assert_eq!((r.id, r.mode, &r.value, r.ok), (*id, *mode, value, *ok));
        }
    }

    /// Longest fields the u16 length allows round-trip; one byte more is refused.
    #[test]
    fn kvp_length_limits(id in any::<u16>(), n in 0usize..64) {
        let name = "N".repeat(n);
        let max_value = u16::MAX as usize - 5 - n;
        let value = "v".repeat(max_value);
        let f = encode_request(id, Mode::Write, &name, Some(&value)).unwrap();
        prop_assert_eq!(decode_request(&f).unwrap().value.map(|v| v.len()), Some(max_value));
        let too_long = "v".repeat(max_value + 1);
        prop_assert!(encode_request(id, Mode::Write, &name, Some(&too_long)).is_err());
        let reply_max = vec![7u8; u16::MAX as usize - 6];
        prop_assert_eq!(decode_reply(&encode_reply(id, 0, &reply_max, true).unwrap()).unwrap().value.len(), reply_max.len());
        prop_assert!(encode_reply(id, 0, &[0u8; u16::MAX as usize - 5], true).is_err());
    }
}

#[test]
fn printer_is_fixed_point_with_six_decimals() {
    // Independent reference: the decimal expansion written by hand.
    assert_eq!(format_number(1.5), "1.500000");
    assert_eq!(format_number(-2.25), "-2.250000");
    assert_eq!(format_number(0.0000015), "0.000002");
    assert_eq!(format_number(1e21), "1000000000000000000000.000000");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(5000))]

    /// Hostile text (braces, colons, commas, keys, numbers, comments, line breaks, any
    /// Unicode) never panics either user of the KRL parser; errors are values.
    #[test]
    fn krl_parsers_never_panic(
        s in "([{}:,;=\r\n ]|DECL|E6POS|E6AXIS|PTP|LIN|X|A1|-?[0-9.e]{1,6}|\\PC){0,60}",
    ) {
        let _ = parse_axis(&s);
        let _ = parse_frame(&s);
        let _ = parse_struct(&s);
        for lit in find_literals(&s) {
            let _ = lit.numbers(&s);
            prop_assert!(lit.span.end <= s.len());
        }
        let lits = find_literals(&s);
        let new = vec![Some([1.0; 6]); lits.len()];
        let _ = rewrite(&s, &lits, &new);
    }
}
