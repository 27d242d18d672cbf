//! `rheograsp materials`: the shipped material presets as a table.

use anyhow::Result;
use rheograsp::material::MaterialPresets;
use std::io::Write;

pub fn run() -> Result<()> {
    let presets = MaterialPresets::shipped();
    let mut out = std::io::stdout().lock();
    writeln!(
        out,
        "{:<22} {:>7} {:>11} {:>11} {:>11} {:>11} {:>7} {:>11} {:>11}  source",
        "name", "gamma", "E1 [Pa]", "E2 [Pa]", "c1 [Pa s]", "c2 [Pa s]", "c3", "alpha1", "alpha2"
    )?;
    for p in presets.presets.values() {
        let m = &p.params;
        writeln!(
            out,
            "{:<22} {:>7.4} {:>11.4e} {:>11.4e} {:>11.4e} {:>11.4e} {:>7.1} {:>11.4e} {:>11.4e}  {}",
            p.name, m.gamma, m.E1, m.E2, m.c1, m.c2, m.c3, m.alpha1, m.alpha2, p.source
        )?;
    }
    Ok(())
}
