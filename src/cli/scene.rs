//! `penumbra scene` (being written).

#[derive(clap::Args)]
pub struct Args {}

pub fn run(_args: Args) -> penumbra::Result<()> {
    Err(penumbra::Error::Request("`penumbra scene` is not available yet".into()))
}
