//! `rheograsp study FILE [--out DIR]`: a strain-measure study
//! (push-and-roll, displacement or force sweep; config/trials3d/).

use anyhow::Result;
use clap::Args;
use rheograsp::trial::study::run_study_file;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct StudyArgs {
    /// Study file.
    file: PathBuf,
    /// Output folder (created if missing).
    #[arg(long, default_value = "out/study")]
    out: PathBuf,
}

pub fn run(args: StudyArgs) -> Result<()> {
    let (summary, written) = run_study_file(&args.file, &args.out)?;
    println!("{}", serde_json::to_string_pretty(&summary)?);
    super::print_written(&written);
    Ok(())
}
