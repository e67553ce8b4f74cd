//! Scheduling priority of CPU work: simulations — the workers' and the API's — run below the
//! threads that answer requests, so reads (and `/healthz`) stay fast while jobs run and
//! trajectories are computed.

/// Lower the calling thread to nice 10. Linux nice values are per thread, and a thread
/// cannot raise itself back without privilege, so this is for threads that do CPU work from
/// now on (rayon's simulation threads, a worker's trial thread, the blocking pool's). Elsewhere
/// a no-op.
pub fn lower_thread_priority() {
    #[cfg(target_os = "linux")]
    // SAFETY: setpriority only reads its integer arguments; who = 0 is the calling thread.
    unsafe {
        libc::setpriority(libc::PRIO_PROCESS, 0, 10);
    }
}
