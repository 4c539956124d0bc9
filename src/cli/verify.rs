//! `penumbra verify` (being written).

#[derive(clap::Args)]
pub struct Args {}

pub fn run(_args: Args) -> penumbra::Result<()> {
    Err(penumbra::Error::Request("`penumbra verify` is not available yet".into()))
}
