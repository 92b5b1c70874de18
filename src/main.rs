//! The `sim` binary; everything it does lives in the `sim-cli` crate under engine/cli.

fn main() {
    quiet_vulkan_device_select();
    sim_cli::main();
}

/// Mesa's implicit Vulkan layer `VK_LAYER_MESA_device_select` ranks the GPUs by asking the Wayland
/// compositor, and without a session (CI, ssh, Slurm, `nohup`: no `XDG_RUNTIME_DIR`) prints
/// "error: XDG_RUNTIME_DIR is invalid or not set in the environment." to stderr twice whenever the
/// figures are drawn, on success too. With no session there is nothing for it to select (the
/// figures pick their own adapter), so it is switched off through the variable its manifest names
/// for that (`disable_environment: NODEVICE_SELECT=1`); a user's own setting of it is kept.
fn quiet_vulkan_device_select() {
    let session =
        std::env::var_os("XDG_RUNTIME_DIR").is_some_and(|d| std::path::Path::new(&d).is_dir());
    if !session && std::env::var_os("NODEVICE_SELECT").is_none() {
        // The environment is written once, as the first thing `main` does, before any thread (of
        // rayon, wgpu or the runner) exists that could read it at the same time.
        #[allow(unsafe_code)]
        // set_var is unsafe only for its race with other threads; there are none yet
        // SAFETY: single-threaded at this point (see above).
        unsafe {
            std::env::set_var("NODEVICE_SELECT", "1");
        }
    }
}
