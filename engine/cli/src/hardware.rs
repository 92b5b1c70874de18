//! `sim run --backend ethercat`: the same run on the rig, over six EtherCAT drives, behind the
//! supervisor and the dry-run gate. Without `--arm` it checks everything it can without sending a
//! frame and says what it would do; with `--arm` it refuses unless the identical run has passed in
//! simulation (`sim_lab::gate`), then brings the drives up and runs. A simulated `sim run` writes
//! the gate record that opens it.

use std::path::PathBuf;

use anyhow::{Result, bail};
use sim_lab::gate::{GateRecord, SpecGate, check_gate, gate_hash};
use sim_lab::rig::{EMULATED_INTERFACE, TimedFault, run_on_rig, segment_config, write_point_gate};
use sim_lab::{BackendChoice, RunRecord, RunSpec};

/// What `--backend` names: a simulated back end, or the rig.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BackendArg {
    Lab(BackendChoice),
    Ethercat,
}

impl BackendArg {
    pub fn parse(s: &str) -> Result<BackendArg, String> {
        match s {
            "ethercat" => Ok(BackendArg::Ethercat),
            _ => BackendChoice::parse(s)
                .map(BackendArg::Lab)
                .ok_or_else(|| format!("expected sim, emulated or ethercat, found `{s}`")),
        }
    }

    /// The simulated back end of the run's spec; the rig's rehearsal is the emulated drives.
    pub fn lab(self) -> BackendChoice {
        match self {
            BackendArg::Lab(b) => b,
            BackendArg::Ethercat => BackendChoice::EmulatedDrives,
        }
    }
}

/// The rig's options of `sim run`.
#[derive(clap::Args, Debug)]
pub struct RigArgs {
    /// With --backend ethercat: the network interface the drives hang off, e.g. eth0; `emulated`
    /// for six AKDs emulated at the frame level on the simulated rig (the whole rig path, gate
    /// included, without hardware).
    #[arg(long, value_name = "IFACE")]
    pub interface: Option<String>,
    /// With --backend ethercat: enable the drives and run. Without it the run stops after its
    /// checks and says what it would do (a dry run).
    #[arg(long)]
    pub arm: bool,
    /// Folder of the dry-run gate's records: a simulated run writes DIR/<hash>.json; the rig runs
    /// only with a passed record of the same hash.
    #[arg(long, value_name = "DIR", default_value = "gate")]
    pub gate: PathBuf,
    /// With --interface emulated: a fault on the wire, KIND[:DRIVE][@SECONDS] (repeatable):
    /// lost-frame@T, short-wkc:D@T (drive D's process data not answered), leave:D@T (the cable
    /// cut before drive D), fault:D@T (drive D in FAULT, 0x603F = 0x7305), drift:D@T (drive D's
    /// clock runs away), sdo-abort:D (drive D aborts the mapping's first download at bring-up).
    /// T is seconds of run time, hold included.
    #[arg(long = "emulated-fault", value_name = "SPEC")]
    pub emulated_faults: Vec<String>,
    /// With --interface emulated: run the cyclic exchange in lockstep, the segment's time one
    /// cycle per exchange instead of the wall clock's. The run is then the same on a loaded
    /// machine as on an idle one, as fast as the machine allows, and the supervisor judges the
    /// deadline and the heartbeat in the segment's time; faults timed by @SECONDS strike at that
    /// time of the run (counted from the drives' enabling), the same cycle on every run.
    #[arg(long)]
    pub lockstep: bool,
}

impl RigArgs {
    /// The `--emulated-fault` options, parsed; the first bad one is the error.
    pub fn faults(&self) -> anyhow::Result<Vec<TimedFault>> {
        self.emulated_faults
            .iter()
            .map(|f| TimedFault::parse(f).map_err(|e| anyhow::anyhow!("--emulated-fault: {e}")))
            .collect()
    }

    /// Refuses `--arm` and `--interface` on a run that does not go to the rig: silently accepted,
    /// they let a user believe the drives were armed, or that a dry run reached them.
    pub fn refuse_off_rig(&self, on_rig: bool) -> anyhow::Result<()> {
        let on_emulated = on_rig && self.interface.as_deref() == Some(EMULATED_INTERFACE);
        if self.lockstep && !on_emulated {
            anyhow::bail!(
                "--lockstep goes only with --backend ethercat --interface {EMULATED_INTERFACE}: real drives keep the wall clock's time"
            );
        }
        if !self.emulated_faults.is_empty() && !on_emulated {
            anyhow::bail!(
                "--emulated-fault goes only with --backend ethercat --interface {EMULATED_INTERFACE} (a fault injected into the emulated wire)"
            );
        }
        self.faults()?;
        if on_rig {
            return Ok(());
        }
        let given: Vec<&str> = [
            self.arm.then_some("--arm"),
            self.interface.as_ref().map(|_| "--interface"),
        ]
        .into_iter()
        .flatten()
        .collect();
        if !given.is_empty() {
            anyhow::bail!(
                "{} only go with --backend ethercat (the rig); this run is a simulation, with nothing to arm",
                given.join(" and ")
            );
        }
        Ok(())
    }
}

/// The command that rehearses a rig command line in simulation: the same arguments with
/// `--backend emulated`, without `--arm` and `--interface`.
pub fn simulation_command(args: &[String]) -> String {
    let mut out = vec!["sim".to_string()];
    let mut it = args.iter().skip(1);
    while let Some(a) = it.next() {
        match a.as_str() {
            // Rig-only switches: the simulated run refuses --lockstep.
            "--arm" | "--lockstep" => {}
            "--interface" | "--backend" | "--emulated-fault" => {
                it.next();
            }
            _ if a.starts_with("--interface=")
                || a.starts_with("--backend=")
                || a.starts_with("--emulated-fault=") => {}
            _ => out.push(a.clone()),
        }
    }
    out.push("--backend".into());
    out.push("emulated".into());
    out.join(" ")
}

/// Writes the gate record of a simulated run and says where. Only at a cycle the EtherCAT drives
/// run (a multiple of 62.5 us, at least 250 us): any other run can never be repeated on the rig.
pub fn write_gate_record(
    spec: &RunSpec,
    controller: &str,
    record: &RunRecord,
    rig: &RigArgs,
) -> Result<()> {
    if let Some((path, r)) = write_point_gate(spec, controller, record, &rig.gate)? {
        say!(
            "gate record {} ({}): {}",
            path.display(),
            verdict(&r),
            margins_line(&r)
        );
    }
    Ok(())
}

fn verdict(r: &GateRecord) -> String {
    match &r.reason {
        None => "passed".into(),
        Some(why) => format!("failed: {why}"),
    }
}

fn margins_line(r: &GateRecord) -> String {
    let m = &r.margins;
    let pc = |x: &sim_lab::gate::Margin| format!("{:.0} %", x.ratio * 100.0);
    let stroke = m.stroke_clearance_mm.map_or("no samples".into(), |c| {
        format!("{c:.1} mm (slider {})", m.stroke_slider)
    });
    format!(
        "stroke clearance {stroke}, of the limits: speed {}, force {}, following error {}, model deviation {}",
        pc(&m.speed_m_per_s),
        pc(&m.force_n),
        pc(&m.following_error_m),
        pc(&m.model_deviation_n)
    )
}

/// The rig run: checks, the gate, and with `--arm` the run itself.
pub fn run(
    spec: &RunSpec,
    controller: &str,
    rig: &RigArgs,
    out: &crate::run::Outputs,
) -> Result<()> {
    let Some(interface) = rig.interface.as_deref() else {
        bail!(
            "--backend ethercat needs --interface IFACE, the port the drives hang off (e.g. eth0)"
        );
    };
    let gate = SpecGate::of(spec, controller)?;
    let period_s = gate.servo_period_s;
    sim_lab::rig::check_rig_period(period_s)?;
    sim_model::motion::check_motion(
        &spec.platform,
        &spec.motion,
        spec.duration_s,
        1.0 / period_s,
    )?;
    let emulated = interface == EMULATED_INTERFACE;
    if !emulated {
        sim_ethercat::check_interface(interface)?;
    }
    let inputs = gate.inputs(spec);
    let hash = gate_hash(&inputs);
    let mut segment_cfg = segment_config(interface, period_s);
    segment_cfg.lockstep = rig.lockstep;
    let mode = if rig.arm {
        "armed"
    } else {
        "dry run, nothing sent"
    };
    say!(
        "rig run ({mode}): {} on EtherCAT {interface}, {}, {} s after a {} s hold, servo period {} us",
        spec.controller.name(),
        spec.motion_label,
        spec.duration_s,
        spec.hold_s,
        period_s * 1e6
    );
    let refused = |e: sim_lab::gate::GateError| {
        let rehearse = simulation_command(&std::env::args().collect::<Vec<_>>());
        let what = if rig.arm {
            "refused to arm"
        } else {
            "--arm would be refused"
        };
        anyhow::anyhow!("{what}: {e}; run it in simulation first: {rehearse}")
    };
    let passed = check_gate(&rig.gate, &inputs).map_err(refused)?;
    say!(
        "gate {hash}: passed in simulation on {} ({})",
        passed.simulated_on,
        margins_line(&passed)
    );
    if !rig.arm {
        let open = if emulated {
            "bring up the emulated segment (six AKDs at the frame level on the simulated rig, no hardware)".to_string()
        } else {
            format!("open a raw socket on {interface}")
        };
        say!(
            "with --arm: {open}, bring six drives to OP (PDOs 0x1600/0x1A00, SYNC0 every {} us, drive watchdog {} ms), enable them in torque mode and run {} ticks behind the supervisor (soft stroke, speed {:.3} m/s, force {:.2} N, following error {} mm, model deviation {} N, deadline {} us, heartbeat {} us)",
            period_s * 1e6,
            segment_cfg.watchdog_s * 1e3,
            ((spec.hold_s + spec.duration_s) / period_s).round(),
            gate.limits.speed_m_per_s,
            gate.limits.force_n,
            gate.limits.following_error_m * 1e3,
            gate.limits.model_deviation_n,
            gate.limits.deadline_s.unwrap_or(0.0) * 1e6,
            gate.limits.heartbeat_s.unwrap_or(0.0) * 1e6,
        );
        // A dry run has no record: its document says so, with the gate it passed.
        crate::emit_json(&serde_json::json!({
            "summary": null,
            "out": null,
            "dry_run": { "gate": hash, "interface": interface },
        }));
        return Ok(());
    }
    let faults = rig.faults()?;
    armed(spec, &gate, &segment_cfg, &faults, out)
}

/// Brings the segment up, checks the drives' rated current against the platform's scaling, and
/// runs behind the supervisor; prints the table and any trips.
fn armed(
    spec: &RunSpec,
    gate: &SpecGate,
    segment_cfg: &sim_ethercat::SegmentConfig,
    faults: &[TimedFault],
    out: &crate::run::Outputs,
) -> Result<()> {
    let record = run_on_rig(
        spec,
        &gate.limits,
        gate.servo_period_s,
        segment_cfg,
        faults,
        &|m| say!("{m}"),
    )?;
    crate::run::print_sliders(&record.summary.sliders);
    crate::run::write_outputs(&record, spec, out)?;
    crate::run::emit_record_json(&record, out);
    if let Some(e) = &record.summary.error {
        bail!(
            "the rig run stopped: {e} (the commands were ramped to zero and the drives disabled)"
        );
    }
    Ok(())
}

/// `sim exp --backend ethercat`: every point of the experiment (of the shard) through the gate
/// first; without `--arm` that is all (a dry run); with it, the points run on the rig one after
/// the other, each brought up and run as `sim run --backend ethercat --arm` would.
pub fn experiment(
    exp: &sim_lab::experiment::Experiment,
    shard: Option<sim_lab::experiment::Shard>,
    rig: &RigArgs,
    rehearse: &str,
) -> Result<Option<Box<sim_lab::experiment::PointRunner<'static>>>> {
    let Some(interface) = rig.interface.clone() else {
        bail!(
            "--backend ethercat needs --interface IFACE, the port the drives hang off (e.g. eth0)"
        );
    };
    if interface != EMULATED_INTERFACE {
        sim_ethercat::check_interface(&interface)?;
    }
    let mut refused = Vec::new();
    let mut period = None;
    for p in exp
        .points
        .iter()
        .filter(|p| shard.is_none_or(|s| s.contains(p.index)))
    {
        let spec = exp.run_spec(p)?;
        let gate = SpecGate::of(&spec, &p.controller.script)?;
        sim_lab::rig::check_rig_period(gate.servo_period_s)?;
        period = Some(gate.servo_period_s);
        let inputs = gate.inputs(&spec);
        let hash = gate_hash(&inputs);
        match check_gate(&rig.gate, &inputs) {
            Ok(r) => say!(
                "gate ok   point {:>4}: {hash} ({})",
                p.index,
                margins_line(&r)
            ),
            Err(e) => {
                say!("gate FAIL point {:>4}: {e}", p.index);
                refused.push(p.index);
            }
        }
    }
    let what = if rig.arm {
        "refused to arm"
    } else {
        "--arm would be refused"
    };
    if !refused.is_empty() {
        bail!(
            "{what}: {} points have not passed in simulation (points {:?}); run the experiment in simulation first: {rehearse}",
            refused.len(),
            refused
        );
    }
    let period_s = period.unwrap_or_default();
    if !rig.arm {
        say!(
            "every point passed in simulation; with --arm: open a raw socket on {interface}, and for each point bring six drives to OP (SYNC0 every {} us), enable them in torque mode and run it behind the supervisor",
            period_s * 1e6
        );
        return Ok(None);
    }
    let mut cfg = segment_config(&interface, period_s);
    cfg.lockstep = rig.lockstep;
    let faults = rig.faults()?;
    let runner = move |spec: &RunSpec| -> Result<RunRecord, sim_lab::experiment::PointFailure> {
        let limits = sim_lab::gate::rig_limits(&spec.platform, period_s);
        Ok(run_on_rig(spec, &limits, period_s, &cfg, &faults, &|m| {
            say!("{m}")
        })?)
    };
    Ok(Some(Box::new(runner)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rehearsal_is_the_same_command_on_the_emulated_drives() {
        let args: Vec<String> = "sim run --controller pid --backend ethercat --interface eth0 --arm --lockstep --period 0.5ms --set kp_n_per_m=1e5"
            .split(' ')
            .map(String::from)
            .collect();
        assert_eq!(
            simulation_command(&args),
            "sim run --controller pid --period 0.5ms --set kp_n_per_m=1e5 --backend emulated"
        );
        let args: Vec<String> = ["sim", "run", "--backend=ethercat", "--interface=eth1"]
            .map(String::from)
            .to_vec();
        assert_eq!(simulation_command(&args), "sim run --backend emulated");
    }

    #[test]
    fn the_backend_names_the_three_choices() {
        assert_eq!(BackendArg::parse("ethercat"), Ok(BackendArg::Ethercat));
        assert_eq!(
            BackendArg::parse("emulated").map(BackendArg::lab),
            Ok(BackendChoice::EmulatedDrives)
        );
        let e = BackendArg::parse("can").expect_err("no such back end");
        assert!(e.contains("ethercat") && e.contains("`can`"), "{e}");
    }
}
