//! `ecoswarm validate FILE`: a scenario or a sweep file checked as a run would check it.

use std::path::Path;

use super::{CliError, Context, say};

pub fn run(file: &Path, ctx: &Context) -> Result<(), CliError> {
    let (_, text) = ecoswarm::scenario::read_scenario_text(file)?;
    if ecoswarm::scenario::first_identifier(&text) == Some("Sweep") {
        let sweep = ecoswarm::sweep::load_sweep_with_base(file, &ctx.assets)?;
        say!(
            "{}: ok (sweep {:?}: {} runs of {}, every run's scenario valid)",
            file.display(),
            sweep.spec.name,
            ecoswarm::sweep::plan(&sweep.spec).len(),
            sweep.base.path.display()
        );
        return Ok(());
    }
    let loaded = super::load_scenario(file, ctx)?;
    say!(
        "{}: ok ({} agents in {} swarm(s), {} obstacles, {} s{})",
        file.display(),
        loaded.scenario.agent_count(),
        loaded.scenario.swarms().len(),
        loaded.scenario.obstacles.len(),
        loaded.scenario.duration_s,
        if loaded.path != file { format!("; bundled {}", loaded.path.display()) } else { String::new() }
    );
    Ok(())
}
