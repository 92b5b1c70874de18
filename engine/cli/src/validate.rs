//! `sim validate`: the plants' accuracy checks, each figure beside its bound.

use anyhow::{Result, bail};
use sim_plant::PlantSettings;
use sim_plant::validate::{run_all, substep_study};

use crate::options::PlatformArgs;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub platform: PlatformArgs,
    /// Also report how the rapier open-loop deviation falls with the number of substeps.
    #[arg(long)]
    pub substeps: bool,
}

fn show(value: f64, unit: &str) -> String {
    match unit {
        "m" => format!("{:.4} um", value * 1e6),
        "" => format!("{:.4} %", value * 100.0),
        u => format!("{value:.3e} {u}"),
    }
}

pub fn run(args: &Args) -> Result<()> {
    let p = args.platform.load()?;
    let settings = PlantSettings::default();
    let r = settings.rapier;
    say!(
        "rapier plant: dt {} ms, {} substeps, {} solver sweeps per substep; reduced plant: RK4, {} per step",
        r.dt_s * 1e3,
        r.substeps,
        r.pgs_iterations,
        settings.reduced.substeps
    );
    let checks = run_all(&p, &settings)?;
    let mut failed = 0;
    for c in &checks {
        let verdict = if c.passed() { "ok  " } else { "FAIL" };
        failed += usize::from(!c.passed());
        say!(
            "{verdict} {:<66} {:>14}  (bound {})",
            c.name,
            show(c.value, c.unit),
            show(c.bound, c.unit)
        );
    }
    let mut substeps = Vec::new();
    if args.substeps {
        say!("\nrapier open loop, z = 10 mm cos(pi t), 0.5 s, against substeps:");
        for (n, e) in substep_study(&p, &settings, &[1, 2, 4, 8, 16])? {
            say!("  {n:>2} substeps: {:.4} um", e * 1e6);
            substeps.push(serde_json::json!({ "substeps": n, "deviation_m": e }));
        }
    }
    crate::emit_json(&serde_json::json!({
        "platform": p.source(),
        "checks": checks.iter().map(|c| serde_json::json!({
            "name": c.name,
            "value": c.value,
            "bound": c.bound,
            // "" is a fraction.
            "unit": c.unit,
            "passed": c.passed(),
        })).collect::<Vec<_>>(),
        "substeps": substeps,
    }));
    if failed > 0 {
        bail!("{failed} of {} checks failed", checks.len());
    }
    say!("all {} checks passed", checks.len());
    Ok(())
}
