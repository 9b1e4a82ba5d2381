//! The panic handler a `no_std` static library must define. Nothing calls it: no exported
//! function reaches a panic (scripts/embedded.sh proves it on the linked Cortex-M4F image
//! with the call-graph check), and the library's profile aborts rather than unwinds.

/// Stop here: there is no caller to return an error to, and no unwinding across C.
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    loop {
        core::hint::spin_loop();
    }
}
