//! The in-process wire between ethercrab and the emulated segment. Whenever the MainDevice's
//! future is polled, the frames it has queued (ethercrab's `PduTx`) are taken, passed through the
//! six drives in ring order and handed back (`PduRx`) within the same poll, as a NIC would return
//! them: no socket, no privileges, no second thread, and the frames are the bytes a raw socket
//! would carry. A frame the drives lose or refuse never comes back, and ethercrab's own timeout
//! reports it.

use std::future::Future;
use std::pin::Pin;
use std::task::{Context, Poll};

use ethercrab::{PduRx, PduTx};

use super::EmulatedRing;

/// ethercrab's frame queues connected to the emulated segment.
pub struct Link {
    tx: PduTx<'static>,
    rx: PduRx<'static>,
    ring: EmulatedRing,
    buf: Vec<u8>,
}

impl Link {
    /// Connects ethercrab's frame queues to `ring`.
    pub fn new(ring: EmulatedRing, tx: PduTx<'static>, rx: PduRx<'static>) -> Link {
        Link {
            tx,
            rx,
            ring,
            buf: Vec::with_capacity(1600),
        }
    }

    /// The segment this wire leads to.
    pub fn ring(&self) -> &EmulatedRing {
        &self.ring
    }

    /// Passes every queued frame through the segment and returns the answers; true if there was one.
    pub fn pump(&mut self) -> bool {
        let mut any = false;
        while let Some(frame) = self.tx.next_sendable_frame() {
            any = true;
            let buf = &mut self.buf;
            let sent = frame.send_blocking(|bytes| {
                buf.clear();
                buf.extend_from_slice(bytes);
                Ok(bytes.len())
            });
            let mut ring = self.ring.lock();
            if let Err(e) = sent {
                ring.note_refused(format!("the MainDevice's frame could not be taken: {e}"));
                continue;
            }
            // The reason of a frame the segment refused is kept in `Ring::refused`; so is that of
            // an answer the MainDevice did not take (it then times out waiting for it).
            if let Ok(true) = ring.process(&mut self.buf)
                && let Err(e) = self.rx.receive_frame(&self.buf)
            {
                ring.note_refused(format!("the MainDevice refused the answer: {e}"));
            }
        }
        any
    }

    /// Runs `fut` to completion on this thread, pumping frames whenever it waits.
    pub fn block_on<F: Future>(&mut self, fut: F) -> F::Output {
        pollster::block_on(Pumped {
            fut: Box::pin(fut),
            link: self,
        })
    }
}

struct Pumped<'a, F: Future> {
    fut: Pin<Box<F>>,
    link: &'a mut Link,
}

impl<F: Future> Future for Pumped<'_, F> {
    type Output = F::Output;

    fn poll(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<F::Output> {
        loop {
            if let Poll::Ready(v) = self.fut.as_mut().poll(cx) {
                return Poll::Ready(v);
            }
            // Frames queued later wake this task, which pumps them on the next poll.
            self.link.tx.replace_waker(cx.waker());
            if !self.link.pump() {
                return Poll::Pending;
            }
        }
    }
}
