//! `rheograsp scene FILE [--out DIR]`: a contact / layered scene, 2D
//! (config/scenes/) or 3D (config/scenes3d/).

use anyhow::Result;
use clap::Args;
use rheograsp::scene::run3d::{is_scene3d_file, run_scene3d_file, write_scene3d_outputs};
use rheograsp::scene::{run_scene_file, write_scene_outputs};
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct SceneArgs {
    /// Scene file.
    file: PathBuf,
    /// Output folder (created if missing).
    #[arg(long, default_value = "out/scene")]
    out: PathBuf,
}

pub fn run(args: SceneArgs) -> Result<()> {
    let SceneArgs { file, out } = args;
    let start = Instant::now();
    let written = if is_scene3d_file(&file)? {
        let run = run_scene3d_file(&file)?;
        write_scene3d_outputs(&out, &run)?
    } else {
        let run = run_scene_file(&file)?;
        write_scene_outputs(&out, &run)?
    };
    println!(
        "scene {} done in {:.3} s; wrote:",
        file.display(),
        start.elapsed().as_secs_f64()
    );
    for p in written {
        println!("  {}", p.display());
    }
    Ok(())
}
