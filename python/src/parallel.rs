//! Work on rayon's threads with the GIL released, stopped promptly by
//! Ctrl-C: the calling (main) thread waits for the workers and, every
//! [`SIGNAL_CHECK`], takes the GIL to run Python's signal handlers; a
//! `KeyboardInterrupt` there stops the workers before their next item and
//! is raised once they have stopped.

use pyo3::prelude::*;
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc, Mutex, OnceLock};
use std::time::Duration;

/// How often the waiting thread looks at Python's signals.
const SIGNAL_CHECK: Duration = Duration::from_millis(50);

/// Pools of a given size, built once (building one costs its threads).
fn pool(threads: usize) -> PyResult<Arc<rayon::ThreadPool>> {
    type Pools = Mutex<Vec<(usize, Arc<rayon::ThreadPool>)>>;
    static POOLS: OnceLock<Pools> = OnceLock::new();
    let mut pools = POOLS
        .get_or_init(|| Mutex::new(Vec::new()))
        .lock()
        .unwrap_or_else(|p| p.into_inner());
    if let Some((_, p)) = pools.iter().find(|(n, _)| *n == threads) {
        return Ok(p.clone());
    }
    let p = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| crate::errors::err(crate::errors::Kind::Input, format!("threads: {e}")))?;
    let p = Arc::new(p);
    pools.push((threads, p.clone()));
    Ok(p)
}

/// `threads` as given (`None`: rayon's global pool, one thread per core).
pub fn check_threads(threads: Option<i64>) -> PyResult<Option<usize>> {
    match threads {
        None => Ok(None),
        Some(n) if (1..=1024).contains(&n) => Ok(Some(n as usize)),
        Some(n) => Err(crate::errors::err(
            crate::errors::Kind::Input,
            format!("threads must be within [1, 1024] (or None: every core), got {n}"),
        )),
    }
}

/// Runs `f` on `pool` (or the global one) with the GIL released.
pub fn install<R: Send>(
    py: Python<'_>,
    threads: Option<usize>,
    f: impl FnOnce() -> R + Send,
) -> PyResult<R> {
    let p = threads.map(pool).transpose()?;
    Ok(py.detach(|| match p {
        Some(p) => p.install(f),
        None => f(),
    }))
}

/// `items.map(f)` in order, in parallel, interruptible by Ctrl-C (then
/// `Err(KeyboardInterrupt)`, the items not begun never run).
pub fn map_interruptible<T: Sync, R: Send>(
    py: Python<'_>,
    items: &[T],
    threads: Option<usize>,
    f: impl Fn(&T) -> R + Sync,
) -> PyResult<Vec<R>> {
    let p = threads.map(pool).transpose()?;
    let stop = AtomicBool::new(false);
    let (out, interrupted) = py.detach(|| {
        let (done_tx, done_rx) = mpsc::channel::<()>();
        std::thread::scope(|s| {
            let worker = s.spawn(|| {
                let run = || {
                    items
                        .par_iter()
                        .map(|x| (!stop.load(Ordering::Relaxed)).then(|| f(x)))
                        .collect::<Vec<Option<R>>>()
                };
                let r = match &p {
                    Some(p) => p.install(run),
                    None => run(),
                };
                let _ = done_tx.send(());
                r
            });
            let mut interrupted: Option<PyErr> = None;
            loop {
                match done_rx.recv_timeout(SIGNAL_CHECK) {
                    Ok(()) | Err(mpsc::RecvTimeoutError::Disconnected) => break,
                    Err(mpsc::RecvTimeoutError::Timeout) => {
                        if interrupted.is_none() {
                            if let Err(e) = Python::attach(|py| py.check_signals()) {
                                interrupted = Some(e);
                                stop.store(true, Ordering::Relaxed);
                            }
                        }
                    }
                }
            }
            (worker.join(), interrupted)
        })
    });
    if let Some(e) = interrupted {
        return Err(e);
    }
    let out = out.map_err(|p| {
        crate::errors::err(
            crate::errors::Kind::Simulation,
            crate::errors::panic_message(p),
        )
    })?;
    Ok(out
        .into_iter()
        .map(|r| r.expect("every item ran: nothing stopped them"))
        .collect())
}
