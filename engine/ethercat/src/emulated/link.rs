//! The in-process wire between ethercrab and the emulated segment: a thread takes each frame the
//! MainDevice queues (ethercrab's `PduTx`), passes it through the six drives and hands the frame
//! that comes back to ethercrab (`PduRx`), as a NIC would. No socket, no privileges; the frames are
//! the bytes a raw socket would carry.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::task::{Wake, Waker};
use std::thread::{self, JoinHandle, Thread};
use std::time::Duration;

use ethercrab::{PduRx, PduTx};

use super::EmulatedRing;

struct Unpark(Thread);

impl Wake for Unpark {
    fn wake(self: Arc<Self>) {
        self.0.unpark();
    }

    fn wake_by_ref(self: &Arc<Self>) {
        self.0.unpark();
    }
}

/// The running frame thread; dropping it stops and joins the thread.
pub struct Link {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Link {
    /// Starts the frame thread between ethercrab's frame queues and `ring`.
    pub fn spawn(
        ring: EmulatedRing,
        mut tx: PduTx<'static>,
        mut rx: PduRx<'static>,
    ) -> std::io::Result<Link> {
        let stop = Arc::new(AtomicBool::new(false));
        let stop_thread = stop.clone();
        let thread = thread::Builder::new()
            .name("ethercat-emulated".into())
            .spawn(move || {
                let waker = Waker::from(Arc::new(Unpark(thread::current())));
                let mut buf = Vec::with_capacity(1600);
                while !stop_thread.load(Ordering::Acquire) && !tx.should_exit() {
                    tx.replace_waker(&waker);
                    let mut sent = false;
                    while let Some(frame) = tx.next_sendable_frame() {
                        sent = true;
                        let ok = frame.send_blocking(|bytes| {
                            buf.clear();
                            buf.extend_from_slice(bytes);
                            Ok(bytes.len())
                        });
                        if ok.is_err() {
                            continue;
                        }
                        // A frame the drives refuse or lose never comes back: the MainDevice
                        // times out, as on a wire. The reason is in `Ring::refused`.
                        if let Ok(true) = ring.lock().process(&mut buf) {
                            let _ = rx.receive_frame(&buf);
                        }
                    }
                    if !sent {
                        thread::park_timeout(Duration::from_millis(20));
                    }
                }
            })?;
        Ok(Link {
            stop,
            thread: Some(thread),
        })
    }
}

impl Drop for Link {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Release);
        if let Some(t) = self.thread.take() {
            t.thread().unpark();
            let _ = t.join();
        }
    }
}
