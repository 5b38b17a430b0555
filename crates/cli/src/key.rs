//! `ppc key new FILE`: a random 32-byte key for an authenticated link (`--key-file` on
//! `ppc robot`, `ppc controller` and `ppc net`), written with mode 0600. An existing file is
//! never overwritten (exit 2, naming it). Copy the file to the other end by a secure channel
//! (scp); both ends must hold the same key.

use std::path::PathBuf;

use crate::Failure;

/// Arguments of `ppc key`.
#[derive(clap::Args, Debug)]
pub(crate) struct Args {
    #[command(subcommand)]
    action: Action,
}

#[derive(clap::Subcommand, Debug)]
enum Action {
    /// Write a new random key (32 bytes from getrandom, mode 0600); refuses an existing file.
    New {
        /// The key file to create.
        file: PathBuf,
    },
}

pub(crate) fn key(args: &Args) -> Result<(), Failure> {
    match &args.action {
        Action::New { file } => {
            match ppc_net::Key::write_new(file) {
                Ok(_) => {}
                Err(e @ ppc_net::KeyFileError::Write { .. }) => return Err(Failure::internal(e)),
                Err(e) => return Err(Failure::input(e)),
            }
            println!(
                "wrote a new 32-byte key to {} (mode 0600); give the same file to both ends: --key-file {}",
                file.display(),
                file.display()
            );
            Ok(())
        }
    }
}
