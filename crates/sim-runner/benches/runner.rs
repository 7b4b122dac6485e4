//! Criterion benches of the run loop.
fn main() {}
