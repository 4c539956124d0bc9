//! `penumbra info` (being written).

#[derive(clap::Args)]
pub struct Args {}

pub fn run(_args: Args) -> penumbra::Result<()> {
    Err(penumbra::Error::Request("`penumbra info` is not available yet".into()))
}
