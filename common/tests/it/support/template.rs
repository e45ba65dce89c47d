//! Text templates for the parsers' property tests (`crate::support::template` of the tests
//! of `common`, `#[path]`-included by those of `controller`): `@` marks a slot for a value,
//! and a valid text is edited character by character into the invalid ones.
#![allow(dead_code)] // each test binary uses what it needs

use proptest::prelude::*;

/// One edit: where (an index into the text, one past its end included), what (0: delete,
/// 1: replace, else insert) and which character.
pub type Edit = (prop::sample::Index, u8, char);

/// Between 1 and `max` edits (exclusive).
pub fn edits(max: usize) -> impl Strategy<Value = Vec<Edit>> {
    prop::collection::vec(
        (any::<prop::sample::Index>(), 0u8..3, any::<char>()),
        1..max,
    )
}

/// `text` with `edits` applied in turn (a delete or replace past the end inserts).
pub fn edited(text: &str, edits: &[Edit]) -> String {
    let mut chars: Vec<char> = text.chars().collect();
    for (at, op, c) in edits {
        let k = at.index(chars.len() + 1);
        match op {
            0 if k < chars.len() => {
                chars.remove(k);
            }
            1 if k < chars.len() => chars[k] = *c,
            _ => chars.insert(k, *c),
        }
    }
    chars.into_iter().collect()
}

/// The number of slots of template `t`.
pub fn slots(t: &str) -> usize {
    t.matches('@').count()
}

/// Template `t` with its slots filled by `values`, in order.
pub fn fill(t: &str, values: &[String]) -> String {
    let mut out = String::new();
    let mut it = values.iter();
    for ch in t.chars() {
        if ch == '@' {
            out.push_str(it.next().expect("one value per slot"));
        } else {
            out.push(ch);
        }
    }
    out
}
