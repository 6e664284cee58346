//! `srp`: the subreflector positioner's command-line front end.
fn main() {}
