# Example: an experiment split over a CI job matrix and merged (experiments/README.md).
# Manual only (workflow_dispatch): the project's own CI is .ci/run.
name: sweep
on:
  workflow_dispatch:
    inputs:
      experiment:
        description: experiment script
        default: experiments/controllers.rhai
jobs:
  shard:
    runs-on: ubuntu-latest
    strategy:
      matrix:
        shard: [1, 2, 3, 4]
    steps:
      - uses: actions/checkout@v4
      - uses: dtolnay/rust-toolchain@1.95
      - run: cargo build --release --locked
      - run: >
          ./target/release/sim exp ${{ inputs.experiment }}
          --shard ${{ matrix.shard }}/4 --out out/shard-${{ matrix.shard }}
      - uses: actions/upload-artifact@v4
        with:
          name: shard-${{ matrix.shard }}
          path: out/shard-${{ matrix.shard }}
  merge:
    needs: shard
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
      - uses: dtolnay/rust-toolchain@1.95
      - run: cargo build --release --locked
      - uses: actions/download-artifact@v4
        with:
          path: shards
      - run: ./target/release/sim merge shards/shard-* --out out/merged
      - uses: actions/upload-artifact@v4
        with:
          name: merged
          path: out/merged
