//! An in-process fuzzer for the parsers, on stable Rust inside `cargo test`: a seeded,
//! deterministic mutator over a corpus of valid samples, every call under `catch_unwind`.
//!
//! Shared by `crates/trical-core/tests/fuzz_models.rs` and
//! `crates/trical-io/tests/fuzz_parsers.rs` (included there with `#[path]`).
//!
//! - `TRICAL_FUZZ_CASES` sets the number of cases per target (default 20,000; the long
//!   run of `scripts/fuzz-long` asks for 10⁶).
//! - `TRICAL_FUZZ_SEED` shifts every target's seed (default 0), so a long run can explore
//!   other inputs than the suite's.
//! - A panicking input is written to `target/fuzz-failures/<target>-<case>.bin` and
//!   printed escaped; the target fails after its last case with every panic listed.
//! - Each target prints one line `fuzz <target>: <cases> cases in <s> s (<rate> cases/s),
//!   <panics> panics, slowest case <ms> ms`, which `scripts/fuzz-long` collects.
#![allow(dead_code)]

use std::cell::RefCell;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;
use std::sync::Once;
use std::time::{Duration, Instant};

use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// Inputs never grow beyond this many bytes (duplications and splices are cut).
pub const MAX_LEN: usize = 64 * 1024;

/// The number of cases per target: `TRICAL_FUZZ_CASES`, or 20,000.
pub fn cases() -> usize {
    std::env::var("TRICAL_FUZZ_CASES")
        .ok()
        .and_then(|s| s.trim().replace('_', "").parse().ok())
        .unwrap_or(20_000)
}

fn seed_offset() -> u64 {
    std::env::var("TRICAL_FUZZ_SEED")
        .ok()
        .and_then(|s| s.trim().parse().ok())
        .unwrap_or(0)
}

/// Tokens that break parsers: non-finite and overflowing numbers, signed zeros, integers
/// past every width, BOM, line endings, quotes, separators, non-UTF-8 sequences.
pub const TRICKY: &[&[u8]] = &[
    b"NaN",
    b"nan",
    b"-nan",
    b"inf",
    b"-inf",
    b"+inf",
    b"Infinity",
    b"1e308",
    b"-1e308",
    b"1e309",
    b"1.7976931348623157e308",
    b"5e-324",
    b"1e-320",
    b"-0",
    b"-0.0",
    b"0",
    b"-1",
    b"1e300",
    b"1e8",
    b"1e12",
    b"4294967295",
    b"4294967296",
    b"-2147483649",
    b"9223372036854775807",
    b"9223372036854775808",
    b"18446744073709551616",
    b"-18446744073709551617",
    b"340282366920938463463374607431768211456",
    b"0x1F",
    b"1_000",
    b"1.",
    b".5",
    b"1.2.3",
    b"+-1",
    b"1e",
    b"e5",
    b"\xef\xbb\xbf",
    b"\r\n",
    b"\r",
    b"\n",
    b"\n\n",
    b"\"",
    b"'",
    b"\"\"",
    b"\"a,b\"",
    b"\"\"\"",
    b",",
    b",,",
    b";",
    b":",
    b"=",
    b"#",
    b"{",
    b"}",
    b"[",
    b"]",
    b"[[",
    b"]]",
    b"{}",
    b"[]",
    b" ",
    b"\t",
    b"\x00",
    b"\x7f",
    b"\xff",
    b"\xfe\xff",
    b"\xc3",
    b"\xc3\x28",
    b"\xed\xa0\x80",
    b"\xf4\x90\x80\x80",
    b"\xe2\x82",
    b"\xc3\xa9",
    b"\xf0\x9f\x92\xa5",
    b"\xe2\x80\xae",
    b"true",
    b"null",
];

/// How a case ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// The parser accepted the input.
    Accepted,
    /// The parser refused it with its documented error.
    Refused,
    /// The parser accepted an input it must refuse, in a way a still open bug (named)
    /// explains. Each target decides this with a probe of that bug, so it stops being
    /// excused, and fails the target, as soon as the bug is fixed.
    Known(&'static str),
}

/// A seeded, deterministic input generator.
pub struct Mutator {
    rng: StdRng,
    corpus: Vec<Vec<u8>>,
    tokens: Vec<&'static [u8]>,
}

impl Mutator {
    /// A generator over `corpus` (valid samples), with `extra` format-specific tokens
    /// next to [`TRICKY`].
    pub fn new(seed: u64, corpus: &[Vec<u8>], extra: &[&'static [u8]]) -> Mutator {
        assert!(!corpus.is_empty(), "a fuzz target needs a corpus");
        let mut tokens: Vec<&'static [u8]> = TRICKY.to_vec();
        tokens.extend_from_slice(extra);
        Mutator {
            rng: StdRng::seed_from_u64(seed),
            corpus: corpus.to_vec(),
            tokens,
        }
    }

    /// The next input: 4 % pure random bytes, 4 % random bytes from the format's
    /// alphabet, 4 % a corpus sample unchanged, the rest a sample with 1–8 mutations.
    pub fn next_input(&mut self) -> Vec<u8> {
        let roll = self.rng.random_range(0..100);
        if roll < 4 {
            let n = self.rng.random_range(0..300);
            return (0..n).map(|_| self.rng.random()).collect();
        }
        if roll < 8 {
            let n = self.rng.random_range(0..300);
            return (0..n).map(|_| self.alphabet_byte()).collect();
        }
        let k = self.rng.random_range(0..self.corpus.len());
        let mut v = self.corpus[k].clone();
        if roll < 12 {
            return v;
        }
        // Mostly one or two mutations (they keep the input close to valid, so the parser
        // gets deep), sometimes many.
        let n = match self.rng.random_range(0..10) {
            0..=4 => 1,
            5..=7 => 2,
            _ => self.rng.random_range(3..=8),
        };
        for _ in 0..n {
            self.mutate(&mut v);
        }
        v.truncate(MAX_LEN);
        v
    }

    fn alphabet_byte(&mut self) -> u8 {
        const A: &[u8] = b"0123456789.,-+eE \t\r\n#\"'=[]{}:;_abcxyzqAXYZ";
        A[self.rng.random_range(0..A.len())]
    }

    fn token(&mut self) -> &'static [u8] {
        self.tokens[self.rng.random_range(0..self.tokens.len())]
    }

    fn pos(&mut self, v: &[u8]) -> usize {
        self.rng.random_range(0..=v.len())
    }

    /// Byte ranges of the lines of `v` (each with its `\n`).
    fn lines(v: &[u8]) -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        let mut start = 0;
        for (i, b) in v.iter().enumerate() {
            if *b == b'\n' {
                out.push((start, i + 1));
                start = i + 1;
            }
        }
        if start < v.len() {
            out.push((start, v.len()));
        }
        out
    }

    /// Byte ranges of the number-like runs of `v` (`-12.5e3`, `42`).
    fn numbers(v: &[u8]) -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        let mut i = 0;
        while i < v.len() {
            let starts = v[i].is_ascii_digit()
                || (matches!(v[i], b'-' | b'+' | b'.')
                    && v.get(i + 1).is_some_and(u8::is_ascii_digit));
            let after_ident = i > 0 && (v[i - 1].is_ascii_alphabetic() || v[i - 1] == b'_');
            if starts && !after_ident {
                let s = i;
                i += 1;
                while i < v.len()
                    && (v[i].is_ascii_digit()
                        || matches!(v[i], b'.' | b'e' | b'E')
                        || (matches!(v[i], b'-' | b'+') && matches!(v[i - 1], b'e' | b'E')))
                {
                    i += 1;
                }
                out.push((s, i));
            } else {
                i += 1;
            }
        }
        out
    }

    fn mutate(&mut self, v: &mut Vec<u8>) {
        match self.rng.random_range(0..17) {
            // A number replaced by a tricky token: the most productive mutation, since
            // it keeps the structure valid and the value hostile.
            0..=3 => {
                let nums = Self::numbers(v);
                if nums.is_empty() {
                    return self.insert_token(v);
                }
                let (s, e) = nums[self.rng.random_range(0..nums.len())];
                let t = self.token();
                v.splice(s..e, t.iter().copied());
            }
            4 | 5 => self.insert_token(v),
            6 => {
                // Flip one bit.
                if !v.is_empty() {
                    let i = self.rng.random_range(0..v.len());
                    v[i] ^= 1 << self.rng.random_range(0..8);
                }
            }
            7 => {
                // A random byte.
                if !v.is_empty() {
                    let i = self.rng.random_range(0..v.len());
                    v[i] = self.rng.random();
                }
            }
            8 => {
                // Truncate.
                let p = self.pos(v);
                v.truncate(p);
            }
            9 => {
                // Delete a range.
                if !v.is_empty() {
                    let s = self.rng.random_range(0..v.len());
                    let e = (s + self.rng.random_range(1..=16)).min(v.len());
                    v.drain(s..e);
                }
            }
            10 => {
                // Duplicate a line (up to 64 times).
                let ls = Self::lines(v);
                if !ls.is_empty() {
                    let (s, e) = ls[self.rng.random_range(0..ls.len())];
                    let line = v[s..e].to_vec();
                    let times = if self.rng.random_bool(0.8) {
                        1
                    } else {
                        self.rng.random_range(2..=64)
                    };
                    let mut rep = Vec::with_capacity(line.len() * times);
                    for _ in 0..times {
                        rep.extend_from_slice(&line);
                    }
                    v.splice(e..e, rep);
                }
            }
            11 => {
                // Delete or swap lines.
                let ls = Self::lines(v);
                if ls.len() >= 2 {
                    let a = self.rng.random_range(0..ls.len());
                    if self.rng.random_bool(0.5) {
                        v.drain(ls[a].0..ls[a].1);
                    } else {
                        let b = self.rng.random_range(0..ls.len());
                        let (x, y) = (ls[a.min(b)], ls[a.max(b)]);
                        if x != y {
                            let mut out = v[..x.0].to_vec();
                            out.extend_from_slice(&v[y.0..y.1]);
                            out.extend_from_slice(&v[x.1..y.0]);
                            out.extend_from_slice(&v[x.0..x.1]);
                            out.extend_from_slice(&v[y.1..]);
                            *v = out;
                        }
                    }
                }
            }
            12 => {
                // A UTF-8 BOM in front.
                v.splice(0..0, *b"\xef\xbb\xbf");
            }
            13 => {
                // CRLF line endings (or CR only).
                let cr_only = self.rng.random_bool(0.2);
                let mut out = Vec::with_capacity(v.len() + v.len() / 8);
                for &b in v.iter() {
                    if b == b'\n' {
                        out.push(b'\r');
                        if !cr_only {
                            out.push(b'\n');
                        }
                    } else {
                        out.push(b);
                    }
                }
                *v = out;
            }
            14 => {
                // Splice in a piece of another sample.
                let k = self.rng.random_range(0..self.corpus.len());
                let other = &self.corpus[k];
                if !other.is_empty() {
                    let s = self.rng.random_range(0..other.len());
                    let e = self.rng.random_range(s..=other.len());
                    let piece = other[s..e].to_vec();
                    let p = self.pos(v);
                    v.splice(p..p, piece);
                }
            }
            15 => {
                // A huge digit string or a long repetition of one token.
                let t: Vec<u8> = if self.rng.random_bool(0.5) {
                    vec![b'9'; self.rng.random_range(20..2000)]
                } else {
                    let t = self.token();
                    t.repeat(self.rng.random_range(2..200))
                };
                let p = self.pos(v);
                v.splice(p..p, t);
            }
            _ => {
                // A non-UTF-8 byte somewhere.
                let p = self.pos(v);
                let b = [0xff, 0xfe, 0xc0, 0x80, 0xed][self.rng.random_range(0..5)];
                v.insert(p, b);
            }
        }
    }

    fn insert_token(&mut self, v: &mut Vec<u8>) {
        let t = self.token();
        let p = self.pos(v);
        v.splice(p..p, t.iter().copied());
    }
}

thread_local! {
    /// Set while a fuzz case runs on this thread: the panic hook records instead of
    /// printing.
    static IN_CASE: RefCell<Option<String>> = const { RefCell::new(None) };
    static ACTIVE: RefCell<bool> = const { RefCell::new(false) };
}

fn install_hook() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if ACTIVE.with(|a| *a.borrow()) {
                let msg = info
                    .payload()
                    .downcast_ref::<&str>()
                    .map(|s| (*s).to_string())
                    .or_else(|| info.payload().downcast_ref::<String>().cloned())
                    .unwrap_or_default();
                let loc = info
                    .location()
                    .map(|l| format!("{}:{}", l.file(), l.line()))
                    .unwrap_or_default();
                IN_CASE.with(|c| *c.borrow_mut() = Some(format!("{msg} at {loc}")));
            } else {
                previous(info);
            }
        }));
    });
}

/// An input shown in a message: printable ASCII as is, everything else escaped, cut at
/// 600 bytes.
pub fn escaped(input: &[u8]) -> String {
    let cut = &input[..input.len().min(600)];
    let mut s: String = cut.escape_ascii().to_string();
    if input.len() > cut.len() {
        s.push_str(&format!("… ({} bytes)", input.len()));
    }
    s
}

fn failures_dir() -> PathBuf {
    // tests run with the crate as working directory; target/ is two levels up.
    let dir = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target"))
        .join("fuzz-failures");
    let _ = std::fs::create_dir_all(&dir);
    dir
}

/// What a target found.
#[derive(Debug)]
pub struct Report {
    /// Cases run.
    pub cases: usize,
    /// Inputs accepted.
    pub accepted: usize,
    /// Inputs accepted that a known bug explains, by bug.
    pub known: std::collections::BTreeMap<&'static str, usize>,
    /// (case, input, panic message) of every panic.
    pub panics: Vec<(usize, Vec<u8>, String)>,
    /// Wall time.
    pub elapsed: Duration,
    /// The slowest case.
    pub slowest: Duration,
}

/// Run `check` on [`cases`] inputs of a [`Mutator`] over `corpus`; `check` returns
/// whether the parser accepted or refused and asserts (panics) on anything undocumented
/// (a refusal without its file or line, an accepted value that is not finite). Fails the
/// test, after the last case, if any case panicked.
pub fn run(
    name: &str,
    seed: u64,
    corpus: &[Vec<u8>],
    extra_tokens: &[&'static [u8]],
    mut check: impl FnMut(&[u8]) -> Outcome,
) -> Report {
    install_hook();
    let n = cases();
    let mut m = Mutator::new(
        seed ^ seed_offset().wrapping_mul(0x9e37_79b9_7f4a_7c15),
        corpus,
        extra_tokens,
    );
    let mut report = Report {
        cases: n,
        accepted: 0,
        known: Default::default(),
        panics: Vec::new(),
        elapsed: Duration::ZERO,
        slowest: Duration::ZERO,
    };
    let start = Instant::now();
    for case in 0..n {
        let input = m.next_input();
        ACTIVE.with(|a| *a.borrow_mut() = true);
        let t = Instant::now();
        let r = catch_unwind(AssertUnwindSafe(|| check(&input)));
        report.slowest = report.slowest.max(t.elapsed());
        ACTIVE.with(|a| *a.borrow_mut() = false);
        match r {
            Ok(Outcome::Accepted) => report.accepted += 1,
            Ok(Outcome::Refused) => {}
            Ok(Outcome::Known(bug)) => *report.known.entry(bug).or_default() += 1,
            Err(_) => {
                let msg = IN_CASE
                    .with(|c| c.borrow_mut().take())
                    .unwrap_or_else(|| "panic".into());
                if report.panics.len() < 100 {
                    let _ =
                        std::fs::write(failures_dir().join(format!("{name}-{case}.bin")), &input);
                }
                if report.panics.len() < 1000 {
                    report.panics.push((case, input, msg));
                }
            }
        }
    }
    report.elapsed = start.elapsed();
    let secs = report.elapsed.as_secs_f64();
    println!(
        "fuzz {name}: {n} cases in {secs:.2} s ({:.0} cases/s), {} accepted, {} panics, slowest case {:.2} ms",
        n as f64 / secs.max(1e-9),
        report.accepted,
        report.panics.len(),
        report.slowest.as_secs_f64() * 1e3
    );
    for (bug, count) in &report.known {
        println!("fuzz {name}: {count} inputs accepted by the known bug: {bug}");
    }
    if !report.panics.is_empty() {
        let mut text = format!(
            "fuzz {name}: {} of {n} inputs panicked (written to {}):\n",
            report.panics.len(),
            failures_dir().display()
        );
        for (case, input, msg) in report.panics.iter().take(10) {
            text.push_str(&format!(
                "  case {case}: {msg}\n    input: {}\n",
                escaped(input)
            ));
        }
        panic!("{text}");
    }
    report
}

/// Bytes as text for the parsers that take `&str`: invalid UTF-8 becomes U+FFFD, so the
/// mutations still reach them.
pub fn lossy(input: &[u8]) -> std::borrow::Cow<'_, str> {
    String::from_utf8_lossy(input)
}

/// Whether every number is finite.
pub fn all_finite<'a>(v: impl IntoIterator<Item = &'a f64>) -> bool {
    v.into_iter().all(|x| x.is_finite())
}
