//! The RAM of an observer as the crate README's memory table states it, on a 64-bit host
//! (its x86-64 column); scripts/firmware_by_cargo_add.sh checks the Cortex-M4F column at
//! compile time on the target.

use clutch_observer::{Observer, ObserverState};

const README: &str = include_str!("../README.md");

/// The byte count in column `col` (1: Cortex-M4F, 2: x86-64) of the README's table row
/// for `what`.
fn readme_bytes(what: &str, col: usize) -> usize {
    let row = format!("| `{what}` |");
    let line = README.lines().find(|l| l.starts_with(&row)).unwrap_or_else(|| panic!("README has no row {row:?}"));
    let cell = line.split('|').nth(col + 1).unwrap_or_else(|| panic!("row {line:?} has no column {col}"));
    cell.trim().parse().unwrap_or_else(|_| panic!("no byte count in {cell:?} of {line:?}"))
}

#[cfg(target_pointer_width = "64")]
#[test]
fn readme_states_the_ram_of_an_observer_on_a_64_bit_host() {
    assert_eq!(core::mem::size_of::<Observer<f32>>(), readme_bytes("Observer<f32>", 2));
    assert_eq!(core::mem::size_of::<ObserverState<f32>>(), readme_bytes("ObserverState<f32>", 2));
    assert_eq!(core::mem::size_of::<Observer<f64>>(), readme_bytes("Observer<f64>", 2));
}
