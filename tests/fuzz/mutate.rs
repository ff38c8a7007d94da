//! Mutations of a valid file, as proptest draws them: flipped bits, cut
//! ends, inserted and deleted runs, repeated runs (huge counts), and numbers
//! replaced by hostile ones. Positions are fractions of the file; an
//! `early` one is pulled towards the start, where headers are.

use proptest::prelude::*;

#[derive(Clone, Debug)]
pub enum Mutation {
    Flip { at: f64, early: bool, bit: u8 },
    Truncate { at: f64 },
    Insert { at: f64, early: bool, bytes: Vec<u8> },
    Delete { at: f64, early: bool, len: usize },
    Repeat { at: f64, early: bool, len: usize, times: usize },
    Number { at: f64, early: bool, with: usize },
}

/// What a number in a text file becomes.
const HOSTILE: [&str; 10] =
    ["-1", "0", "-0", "1e39", "NaN", "inf", "99999999999999999999", "4294967296", "1e-45", "-2147483649"];

pub fn mutation() -> impl Strategy<Value = Mutation> {
    let at = 0.0..1.0f64;
    prop_oneof![
        3 => (at.clone(), any::<bool>(), 0u8..8).prop_map(|(at, early, bit)| Mutation::Flip { at, early, bit }),
        1 => at.clone().prop_map(|at| Mutation::Truncate { at }),
        1 => (at.clone(), any::<bool>(), prop::collection::vec(any::<u8>(), 1..16))
            .prop_map(|(at, early, bytes)| Mutation::Insert { at, early, bytes }),
        1 => (at.clone(), any::<bool>(), 1usize..64).prop_map(|(at, early, len)| Mutation::Delete { at, early, len }),
        1 => (at.clone(), any::<bool>(), 1usize..32, 2usize..64)
            .prop_map(|(at, early, len, times)| Mutation::Repeat { at, early, len, times }),
        2 => (at, any::<bool>(), 0..HOSTILE.len()).prop_map(|(at, early, with)| Mutation::Number { at, early, with }),
    ]
}

fn index(at: f64, early: bool, len: usize) -> usize {
    let f = if early { at.powi(4) } else { at };
    ((f * len as f64) as usize).min(len.saturating_sub(1))
}

/// `seed` with `mutations` applied in turn.
pub fn apply(seed: &[u8], mutations: &[Mutation]) -> Vec<u8> {
    let mut b = seed.to_vec();
    for m in mutations {
        if b.is_empty() {
            break;
        }
        let n = b.len();
        match *m {
            Mutation::Flip { at, early, bit } => b[index(at, early, n)] ^= 1 << bit,
            Mutation::Truncate { at } => b.truncate(index(at, false, n)),
            Mutation::Insert { at, early, ref bytes } => {
                let i = index(at, early, n);
                b.splice(i..i, bytes.iter().copied());
            }
            Mutation::Delete { at, early, len } => {
                let i = index(at, early, n);
                b.drain(i..(i + len).min(n));
            }
            Mutation::Repeat { at, early, len, times } => {
                let i = index(at, early, n);
                let run = b[i..(i + len).min(n)].to_vec();
                for _ in 1..times {
                    b.splice(i..i, run.iter().copied());
                }
            }
            Mutation::Number { at, early, with } => {
                let from = index(at, early, n);
                let Some(start) = b[from..].iter().position(u8::is_ascii_digit).map(|p| from + p) else { continue };
                let end = b[start..].iter().position(|c| !(c.is_ascii_digit() || *c == b'.')).map_or(n, |p| start + p);
                b.splice(start..end, HOSTILE[with].bytes());
            }
        }
    }
    b
}
