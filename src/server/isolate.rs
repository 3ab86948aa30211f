//! Queries evaluated in worker processes, so that a query whose time runs out frees its core.
//!
//! oxigraph checks a query's cancellation token only where it reads the store: a cross product
//! of sides already read, an aggregate over `VALUES` or a sort goes on computing after the
//! token is cancelled, holding a core and its memory for as long as it likes, and a thread
//! cannot be stopped from outside. A process can. The pool forks workers from the server, so
//! each shares the loaded store copy-on-write (no copy, no reload); a query goes to an idle
//! worker over a pipe and its answer comes back the same way. When the deadline passes first,
//! the worker is killed with SIGKILL (its memory goes back to the system at once) and a new one
//! is forked when next needed. Forking per query instead cost 3 ms a query.
//!
//! The server's side of the pipes is asynchronous: a request waits for its worker on the
//! server's own threads, with no hop through a blocking thread (two thread wake-ups a query,
//! about a fifth of the throughput under load).
//!
//! All forks happen on one thread of the pool's own, which lives as long as the pool: a worker
//! is killed when that thread ends (`PR_SET_PDEATHSIG`), so no worker outlives the server.
//! After an update the workers' copies are stale: [`Pool::invalidate`] retires them.

use crate::sparql::{Answer, Output, SparqlError};
use std::os::fd::{FromRawFd, OwnedFd};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{mpsc, Mutex};
use std::time::Instant;
use tokio::net::unix::pipe;
use tokio::sync::{oneshot, Semaphore};

/// What a worker answers a request with (it runs in the worker, after the fork).
pub type Handler = dyn Fn(&[u8]) -> Result<Answer, SparqlError> + Send + Sync;

/// A worker process, killed and reaped when dropped: a worker dropped mid-request (its
/// deadline passed, its client left) is in a state nobody knows.
struct Process(i32);

impl Drop for Process {
    fn drop(&mut self) {
        let pid = self.0;
        // SAFETY: pid is this process's own child, not yet reaped (reaped once, below).
        unsafe { libc::kill(pid, libc::SIGKILL) };
        let reap = move || {
            let mut status = 0;
            // SAFETY: as above.
            unsafe { libc::waitpid(pid, &mut status, 0) };
        };
        // the kernel frees a large worker's memory before the wait returns: not on a server thread
        match tokio::runtime::Handle::try_current() {
            Ok(h) => drop(h.spawn_blocking(reap)),
            Err(_) => reap(),
        }
    }
}

/// A forked process and the server's ends of its request and answer pipes.
type Forked = (Process, OwnedFd, OwnedFd);

/// A live worker with its pipes, and the pool generation it was forked in.
struct Worker {
    to: pipe::Sender,
    from: pipe::Receiver,
    generation: u64,
    _process: Process,
}

impl Worker {
    /// Sends one request and waits for its answer.
    async fn ask(&self, request: &[u8]) -> std::io::Result<Vec<u8>> {
        let len = u32::try_from(request.len()).map_err(|_| std::io::ErrorKind::InvalidInput)?;
        let mut frame = Vec::with_capacity(4 + request.len());
        frame.extend_from_slice(&len.to_le_bytes());
        frame.extend_from_slice(request);
        let mut sent = 0;
        while sent < frame.len() {
            self.to.writable().await?;
            match self.to.try_write(&frame[sent..]) {
                Ok(n) => sent += n,
                Err(e) if retry(&e) => {}
                Err(e) => return Err(e),
            }
        }
        let mut len = [0u8; 4];
        self.receive(&mut len).await?;
        let mut answer = vec![0u8; u32::from_le_bytes(len) as usize];
        self.receive(&mut answer).await?;
        Ok(answer)
    }

    async fn receive(&self, mut buf: &mut [u8]) -> std::io::Result<()> {
        while !buf.is_empty() {
            self.from.readable().await?;
            match self.from.try_read(buf) {
                Ok(0) => return Err(std::io::ErrorKind::UnexpectedEof.into()),
                Ok(n) => buf = &mut buf[n..],
                Err(e) if retry(&e) => {}
                Err(e) => return Err(e),
            }
        }
        Ok(())
    }
}

fn retry(e: &std::io::Error) -> bool {
    matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::Interrupted)
}

/// A pool of at most `max` worker processes.
pub struct Pool {
    idle: Mutex<Vec<Worker>>,
    /// One permit per worker process the pool may have; a request holds one while it runs.
    slots: Semaphore,
    max: usize,
    generation: AtomicU64,
    spawner: mpsc::Sender<oneshot::Sender<std::io::Result<Forked>>>,
}

impl Pool {
    /// A pool whose workers answer with `handler`; none is forked before the first request.
    pub fn new(max: usize, handler: Box<Handler>) -> Self {
        let (tx, rx) = mpsc::channel::<oneshot::Sender<std::io::Result<Forked>>>();
        std::thread::Builder::new()
            .name("semmap-query-workers".into())
            // a worker runs on a copy of this thread's stack: room for the deepest query
            // `guard::check_complexity` lets through
            .stack_size(64 << 20)
            .spawn(move || {
                for reply in rx {
                    // a requester gone meanwhile drops the new worker, which kills it
                    let _ = reply.send(fork_worker(&*handler));
                }
            })
            .expect("a thread for the query workers");
        let max = max.max(1);
        Self {
            idle: Mutex::new(Vec::new()),
            slots: Semaphore::new(max),
            max,
            generation: AtomicU64::new(0),
            spawner: tx,
        }
    }

    /// Workers forked before this call are retired (after an update: their store is stale).
    pub fn invalidate(&self) {
        self.generation.fetch_add(1, Ordering::SeqCst);
        drop(std::mem::take(&mut *self.lock()));
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Vec<Worker>> {
        self.idle.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Sends `request` to a worker and returns its answer, or [`SparqlError::Cancelled`] when
    /// `deadline` passes first (waiting for a free worker included).
    pub async fn run(&self, request: &[u8], deadline: Instant) -> Result<Answer, SparqlError> {
        let deadline = tokio::time::Instant::from_std(deadline);
        let _slot = match tokio::time::timeout_at(deadline, self.slots.acquire()).await {
            Ok(Ok(permit)) => permit,
            Ok(Err(_)) => return Err(SparqlError::Evaluation("the query workers are shut down".into())),
            Err(_) => return Err(SparqlError::Cancelled),
        };
        let worker = match self.take_idle() {
            Some(w) => w,
            None => self.fork().await?,
        };
        match tokio::time::timeout_at(deadline, worker.ask(request)).await {
            Ok(Ok(bytes)) => {
                self.release(worker);
                decode(&bytes)
            }
            // the worker died (its pipe closed): dropped, and a new one forked when needed
            Ok(Err(_)) => Err(SparqlError::Evaluation("the query's worker process ended without an answer".into())),
            Err(_) => Err(SparqlError::Cancelled),
        }
    }

    /// An idle worker of the current generation; stale ones met on the way are dropped.
    fn take_idle(&self) -> Option<Worker> {
        let now = self.generation.load(Ordering::SeqCst);
        let mut idle = self.lock();
        while let Some(w) = idle.pop() {
            if w.generation == now {
                return Some(w);
            }
        }
        None
    }

    async fn fork(&self) -> Result<Worker, SparqlError> {
        let generation = self.generation.load(Ordering::SeqCst);
        let failed = |why: String| SparqlError::Evaluation(format!("cannot start a process for the query: {why}"));
        let (tx, rx) = oneshot::channel();
        self.spawner.send(tx).map_err(|_| failed("the pool's thread is gone".into()))?;
        let (process, to, from) =
            rx.await.map_err(|_| failed("the pool's thread is gone".into()))?.map_err(|e| failed(e.to_string()))?;
        let to = pipe::Sender::from_owned_fd(to).map_err(|e| failed(e.to_string()))?;
        let from = pipe::Receiver::from_owned_fd(from).map_err(|e| failed(e.to_string()))?;
        Ok(Worker { to, from, generation, _process: process })
    }

    fn release(&self, w: Worker) {
        let mut idle = self.lock();
        if w.generation == self.generation.load(Ordering::SeqCst) && idle.len() < self.max {
            idle.push(w);
        }
    }
}

/// Forks a worker that answers requests with `handler` until its request pipe closes.
fn fork_worker(handler: &Handler) -> std::io::Result<Forked> {
    let pipe = || {
        let mut fds = [0; 2];
        // SAFETY: pipe2 writes two descriptors into the array it is given.
        if unsafe { libc::pipe2(fds.as_mut_ptr(), libc::O_CLOEXEC) } != 0 {
            return Err(std::io::Error::last_os_error());
        }
        Ok(fds)
    };
    let [req_r, req_w] = pipe()?;
    let [ans_r, ans_w] = pipe().inspect_err(|_| unsafe {
        libc::close(req_r);
        libc::close(req_w);
    })?;
    let parent = std::process::id() as i32;
    // SAFETY: the child keeps only its two pipe ends (and the standard streams), evaluates
    // and leaves with _exit, running no destructor or exit handler of the server's.
    let pid = unsafe { libc::fork() };
    if pid == 0 {
        // SAFETY: only the child's own state changes: its descriptors, signal dispositions
        // and the signal it gets when the forking thread ends.
        unsafe {
            let (lo, hi) = (req_r.min(ans_w) as u32, req_r.max(ans_w) as u32);
            libc::close_range(3, lo - 1, 0);
            if hi > lo + 1 {
                libc::close_range(lo + 1, hi - 1, 0);
            }
            libc::close_range(hi + 1, u32::MAX, 0);
            libc::signal(libc::SIGINT, libc::SIG_DFL);
            libc::signal(libc::SIGTERM, libc::SIG_DFL);
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
            if libc::getppid() != parent {
                libc::_exit(0);
            }
        }
        serve_requests(req_r, ans_w, handler);
    }
    // SAFETY: the parent closes the child's ends of the pipes, once.
    unsafe {
        libc::close(req_r);
        libc::close(ans_w);
    }
    if pid < 0 {
        let e = std::io::Error::last_os_error();
        // SAFETY: the parent's ends, closed once as no worker holds them.
        unsafe {
            libc::close(req_w);
            libc::close(ans_r);
        }
        return Err(e);
    }
    // SAFETY: the parent's ends, owned from here on by the worker's pipes.
    Ok(unsafe { (Process(pid), OwnedFd::from_raw_fd(req_w), OwnedFd::from_raw_fd(ans_r)) })
}

/// The worker's loop: a request in, an answer out, until the server closes the pipe.
fn serve_requests(from: i32, to: i32, handler: &Handler) -> ! {
    while let Some(request) = read_frame(from) {
        let answer = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| handler(&request)))
            .unwrap_or_else(|_| Err(SparqlError::Evaluation("the query's evaluation failed".into())));
        if !write_frame(to, &encode(&answer)) {
            break;
        }
    }
    // SAFETY: ends the worker without unwinding into the server's copy of the stack.
    unsafe { libc::_exit(0) }
}

/// A frame: its length (u32 LE), then its bytes.
fn write_frame(fd: i32, payload: &[u8]) -> bool {
    let Ok(len) = u32::try_from(payload.len()) else { return false };
    let mut frame = Vec::with_capacity(4 + payload.len());
    frame.extend_from_slice(&len.to_le_bytes());
    frame.extend_from_slice(payload);
    let mut bytes = &frame[..];
    while !bytes.is_empty() {
        // SAFETY: writes from a live slice of the given length.
        let n = unsafe { libc::write(fd, bytes.as_ptr().cast(), bytes.len()) };
        if n < 0 && std::io::Error::last_os_error().kind() == std::io::ErrorKind::Interrupted {
            continue;
        }
        if n <= 0 {
            return false;
        }
        bytes = &bytes[n as usize..];
    }
    true
}

/// The next frame, or `None` when the server closed the pipe.
fn read_frame(fd: i32) -> Option<Vec<u8>> {
    let mut len = [0u8; 4];
    read_exact(fd, &mut len)?;
    let mut out = vec![0u8; u32::from_le_bytes(len) as usize];
    read_exact(fd, &mut out)?;
    Some(out)
}

fn read_exact(fd: i32, mut buf: &mut [u8]) -> Option<()> {
    while !buf.is_empty() {
        // SAFETY: reads into a live buffer of the given length.
        let n = unsafe { libc::read(fd, buf.as_mut_ptr().cast(), buf.len()) };
        if n < 0 && std::io::Error::last_os_error().kind() == std::io::ErrorKind::Interrupted {
            continue;
        }
        if n <= 0 {
            return None;
        }
        buf = &mut buf[n as usize..];
    }
    Some(())
}

/// The answer as bytes: 0, truncated, rows (u64 LE), body; or 1, the error's kind, its message.
fn encode(answer: &Result<Answer, SparqlError>) -> Vec<u8> {
    match answer {
        Ok(a) => {
            let code = a.output.code();
            let mut out = vec![0, u8::from(a.truncated)];
            out.extend_from_slice(&(a.rows as u64).to_le_bytes());
            out.push(code.len() as u8);
            out.extend_from_slice(code.as_bytes());
            out.extend_from_slice(&a.body);
            out
        }
        Err(e) => {
            let kind = match e {
                SparqlError::Syntax(_) => 0,
                SparqlError::Format(_) => 1,
                SparqlError::Cancelled => 2,
                SparqlError::Unsupported(_) => 3,
                _ => 4,
            };
            let mut out = vec![1, kind];
            out.extend_from_slice(e.to_string().as_bytes());
            out
        }
    }
}

fn decode(bytes: &[u8]) -> Result<Answer, SparqlError> {
    match bytes {
        [0, truncated, rest @ ..] if rest.len() > 8 && rest.len() > 9 + rest[8] as usize => {
            let rows = u64::from_le_bytes(rest[..8].try_into().expect("eight bytes")) as usize;
            let code = std::str::from_utf8(&rest[9..9 + rest[8] as usize]).ok();
            let output = code
                .and_then(Output::from_code)
                .ok_or_else(|| SparqlError::Evaluation("the query's worker named no known format".into()))?;
            Ok(Answer { output, body: rest[9 + rest[8] as usize..].to_vec(), rows, truncated: *truncated == 1 })
        }
        [1, kind, message @ ..] => {
            let m = String::from_utf8_lossy(message).into_owned();
            Err(match kind {
                0 => SparqlError::Syntax(m),
                1 => SparqlError::Format(m),
                2 => SparqlError::Cancelled,
                3 => SparqlError::Unsupported(m),
                _ => SparqlError::Evaluation(m),
            })
        }
        _ => Err(SparqlError::Evaluation("the query's worker sent a malformed answer".into())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[tokio::test]
    async fn answers_and_errors_come_back_and_a_runaway_is_killed() {
        let pool = Pool::new(
            2,
            Box::new(|req: &[u8]| match req {
                b"spin" => loop {
                    std::hint::black_box(0u64);
                },
                b"fail" => Err(SparqlError::Unsupported("no SERVICE".into())),
                other => Ok(Answer { output: Output::Table, body: other.to_vec(), rows: 1, truncated: true }),
            }),
        );
        let soon = || Instant::now() + Duration::from_secs(5);
        let a = pool.run(b"n\r\n3\r\n", soon()).await.unwrap();
        assert_eq!((a.body.as_slice(), a.rows, a.truncated, a.output), (&b"n\r\n3\r\n"[..], 1, true, Output::Table));
        let e = pool.run(b"fail", soon()).await.unwrap_err();
        assert!(matches!(e, SparqlError::Unsupported(ref m) if m == "no SERVICE"), "{e:?}");
        let t = Instant::now();
        let e = pool.run(b"spin", Instant::now() + Duration::from_millis(200)).await.unwrap_err();
        assert!(matches!(e, SparqlError::Cancelled), "{e:?}");
        assert!(t.elapsed() < Duration::from_secs(2), "{:?}", t.elapsed());
        // the killed worker is replaced; two at a time share the pool's two workers
        for i in 0..5u8 {
            let (one, two) = ([i], [i, i]);
            let (a, b) = tokio::join!(pool.run(&one, soon()), pool.run(&two, soon()));
            assert_eq!((a.unwrap().body, b.unwrap().body), (vec![i], vec![i, i]));
        }
        assert!(pool.lock().len() <= 2 && pool.slots.available_permits() == 2);
        pool.invalidate();
        assert!(pool.lock().is_empty());
        assert_eq!(pool.run(b"x", soon()).await.unwrap().body, b"x");
    }
}
