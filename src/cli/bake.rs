//! `penumbra bake` (being written).

#[derive(clap::Args)]
pub struct Args {}

pub fn run(_args: Args) -> penumbra::Result<()> {
    Err(penumbra::Error::Request("`penumbra bake` is not available yet".into()))
}
