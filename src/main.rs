//! The `penumbra` command: a thin layer over the library; see `penumbra --help`.

mod cli;

fn main() {
    std::process::exit(cli::main());
}
