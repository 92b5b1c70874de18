//! The transport's raw socket (`EthercatSegment::open`, ethercrab's Linux frame task) against the
//! six emulated drives on the other end of a veth pair: the real socket path, no hardware. Needs
//! root with CAP_NET_ADMIN and CAP_NET_RAW, and `ip`; without them it says why it did not run and
//! passes. The pair lives in a network namespace the test creates (named after the process id) and
//! deletes, and the test's thread enters it, so the host's links are never touched.

mod common;

use std::process::Command;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use pnet_datalink::Channel;
use sim_ethercat::emulated::state;
use sim_ethercat::{EmulatedRing, EthercatSegment};

/// A network namespace with a veth pair in it, both ends up; deleted (with the pair) on drop.
struct Veth {
    namespace: String,
    master: String,
    drives: String,
}

fn ip(args: &[&str]) -> Result<(), String> {
    let out = Command::new("ip")
        .args(args)
        .output()
        .map_err(|e| format!("ip: {e}"))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!(
            "ip {}: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr).trim()
        ))
    }
}

impl Veth {
    fn create() -> Result<Veth, String> {
        let id = std::process::id() % 100_000;
        let v = Veth {
            namespace: format!("sim-ethercat-{id}"),
            master: format!("ecm{id}"),
            drives: format!("ecs{id}"),
        };
        ip(&["netns", "add", &v.namespace])?;
        let n = v.namespace.as_str();
        let made = ip(&[
            "-n", n, "link", "add", &v.master, "type", "veth", "peer", "name", &v.drives,
        ])
        .and_then(|()| ip(&["-n", n, "link", "set", &v.master, "up"]))
        .and_then(|()| ip(&["-n", n, "link", "set", &v.drives, "up"]));
        // On failure `v` drops here and deletes the namespace.
        made.map(|()| v)
    }

    /// Moves the calling thread into the namespace (setns(2)); threads it starts inherit it.
    fn enter(&self) -> Result<(), String> {
        let path = format!("/run/netns/{}", self.namespace);
        let ns = std::fs::File::open(&path).map_err(|e| format!("{path}: {e}"))?;
        nix::sched::setns(&ns, nix::sched::CloneFlags::CLONE_NEWNET)
            .map_err(|e| format!("setns {path}: {e}"))
    }
}

impl Drop for Veth {
    fn drop(&mut self) {
        // Clean-up: a namespace that is already gone is fine.
        ip(&["netns", "del", &self.namespace]).ok();
    }
}

/// The drives' end: every EtherCAT frame from the MainDevice through the ring and back.
fn serve(ring: EmulatedRing, interface: &str, stop: Arc<AtomicBool>) -> Result<(), String> {
    let iface = pnet_datalink::interfaces()
        .into_iter()
        .find(|i| i.name == interface)
        .ok_or_else(|| format!("no interface {interface}"))?;
    let cfg = pnet_datalink::Config {
        read_timeout: Some(Duration::from_millis(10)),
        ..Default::default()
    };
    let (mut tx, mut rx) = match pnet_datalink::channel(&iface, cfg) {
        Ok(Channel::Ethernet(tx, rx)) => (tx, rx),
        Ok(_) => return Err("not an Ethernet channel".into()),
        Err(e) => return Err(format!("channel on {interface}: {e}")),
    };
    std::thread::spawn(move || {
        while !stop.load(Ordering::Acquire) {
            let Ok(frame) = rx.next() else { continue };
            // EtherCAT from the MainDevice only: not our own answers coming back on the socket.
            if frame.len() < 14 || frame[12..14] != [0x88, 0xA4] || frame[6] & 0x02 != 0 {
                continue;
            }
            let mut buf = frame.to_vec();
            if let Ok(true) = ring.lock().process(&mut buf) {
                let _ = tx.send_to(&buf, None);
            }
        }
    });
    Ok(())
}

#[test]
fn the_raw_socket_transport_brings_the_emulated_drives_up_over_a_veth_pair() {
    let uid = Command::new("id").arg("-u").output();
    if !uid.is_ok_and(|o| o.stdout.starts_with(b"0\n")) {
        eprintln!("not root: the veth test needs CAP_NET_ADMIN and CAP_NET_RAW; skipped");
        return;
    }
    let veth = match Veth::create() {
        Ok(v) => v,
        Err(e) => {
            eprintln!("no veth pair ({e}); skipped");
            return;
        }
    };
    // The host does not see the pair. Everything that opens a socket runs on a thread inside the
    // namespace: the test harness's own thread stays in the host's.
    assert!(
        sim_ethercat::check_interface(&veth.master).is_err(),
        "{} is on the host",
        veth.master
    );
    let inside = std::thread::scope(|scope| {
        scope
            .spawn(|| -> Result<(), String> {
                // Root made the namespace: entering it must work.
                veth.enter().expect("enter the namespace");
                let ring = common::ring();
                let stop = Arc::new(AtomicBool::new(false));
                serve(ring.clone(), &veth.drives, stop.clone()).expect("drives' end");
                let mut cfg = common::config();
                cfg.interface = veth.master.clone();
                let mut seg = match EthercatSegment::open(&cfg) {
                    Ok(s) => s,
                    // Root without CAP_NET_RAW (a container that drops it): nothing to test here.
                    Err(e @ sim_ethercat::EthercatError::Socket { .. }) => {
                        stop.store(true, Ordering::Release);
                        return Err(e.to_string());
                    }
                    Err(e) => panic!("bring-up over the raw socket: {e}"),
                };
                assert_eq!(seg.drives.len(), 6);
                assert_eq!(seg.interface, veth.master);
                {
                    let r = ring.lock();
                    for d in &r.drives {
                        assert_eq!(d.al_state(), state::OP, "drive {}", d.number);
                        assert_eq!(d.downloads().len(), 22, "drive {}", d.number);
                    }
                }
                common::enable(&mut seg);
                drop(seg);
                stop.store(true, Ordering::Release);
                assert!(ring.lock().refused.is_empty());
                Ok(())
            })
            .join()
    });
    match inside {
        Ok(Ok(())) => {}
        Ok(Err(e)) => eprintln!("{e}; skipped"),
        Err(panic) => std::panic::resume_unwind(panic),
    }
    drop(veth);
}
