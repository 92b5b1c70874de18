//! The `sim` binary; everything it does lives in the `sim-cli` crate under engine/cli.

fn main() {
    sim_cli::main();
}
