//! `rheograsp scene FILE [--out DIR] [--bag]`: a contact / layered scene,
//! 2D (config/scenes/) or 3D (config/scenes3d/).

use anyhow::Result;
use clap::Args;
use rheograsp::output::atomic::StagedDir;
use rheograsp::ros::scenario::ScenarioBag;
use rheograsp::scene::config::load_scene;
use rheograsp::scene::output::run_setup_observed;
use rheograsp::scene::run3d::{
    is_scene3d_file, load_scene3d, run_scene3d_observed, summary3d_json, write_scene3d_outputs,
    Scene3dRun,
};
use rheograsp::scene::write_scene_outputs;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args, Debug)]
pub struct SceneArgs {
    /// Scene file.
    file: PathBuf,
    /// Output folder (created if missing).
    #[arg(long, default_value = "out/scene")]
    out: PathBuf,
    /// Also write a ROS 2 bag folder DIR/bag (ros2 bag play, Foxglove).
    #[arg(long)]
    bag: bool,
}

pub fn run(args: SceneArgs) -> Result<()> {
    let SceneArgs { file, out, bag } = args;
    let start = Instant::now();
    // The bag is recorded into a staging folder and moved to DIR/bag only
    // once every other output is written.
    let staged = if bag {
        std::fs::create_dir_all(&out)?;
        Some(StagedDir::new(&out, "bag")?)
    } else {
        None
    };
    let mut recorder = match &staged {
        Some(s) => Some(ScenarioBag::create(s.dir())?),
        None => None,
    };
    let mut written = if is_scene3d_file(&file)? {
        let setup = load_scene3d(&file)?;
        let result = match recorder.as_mut() {
            Some(r) => run_scene3d_observed(&setup, |_| {}, r)?,
            None => run_scene3d_observed(&setup, |_| {}, &mut ())?,
        };
        let summary = summary3d_json(&setup, &result);
        let run = Scene3dRun {
            setup,
            result,
            summary,
        };
        if let Some(r) = recorder.take() {
            r.finish()?;
        }
        write_scene3d_outputs(&out, &run)?
    } else {
        let setup = load_scene(&file)?;
        let run = match recorder.as_mut() {
            Some(r) => run_setup_observed(setup, r)?,
            None => run_setup_observed(setup, &mut ())?,
        };
        if let Some(r) = recorder.take() {
            r.finish()?;
        }
        write_scene_outputs(&out, &run)?
    };
    if let Some(s) = staged {
        written.push(s.install(&out.join("bag"))?);
    }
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
