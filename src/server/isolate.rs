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
//! All forks happen on one thread of the pool's own, which lives as long as the pool: a worker
//! is killed when that thread ends (`PR_SET_PDEATHSIG`), so no worker outlives the server.
//! After an update the workers' copies are stale: [`Pool::invalidate`] retires them.

use crate::sparql::{Answer, Output, SparqlError};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{mpsc, Condvar, Mutex};
use std::time::Instant;

/// What a worker answers a request with (it runs in the worker, after the fork).
pub type Handler = dyn Fn(&[u8]) -> Result<Answer, SparqlError> + Send + Sync;

/// One worker process and its two pipes.
struct Worker {
    pid: i32,
    to: i32,
    from: i32,
    generation: u64,
}

impl Worker {
    fn kill(self) {
        // SAFETY: pid is this process's own child, not yet reaped; the descriptors are the
        // worker's pipes, closed once here.
        unsafe {
            libc::kill(self.pid, libc::SIGKILL);
            let mut status = 0;
            libc::waitpid(self.pid, &mut status, 0);
            libc::close(self.to);
            libc::close(self.from);
        }
    }
}

/// The idle workers, and how many workers live or are being forked (at most `Pool::max`).
type Slots = (Vec<Worker>, usize);

/// Kills a worker and frees its slot.
fn retire(slots: &mut Slots, w: Worker) {
    w.kill();
    slots.1 -= 1;
}

/// A pool of at most `max` worker processes.
pub struct Pool {
    idle: Mutex<Slots>,
    returned: Condvar,
    max: usize,
    generation: AtomicU64,
    spawner: Mutex<mpsc::Sender<mpsc::Sender<Result<Worker, String>>>>,
}

impl Pool {
    /// A pool whose workers answer with `handler`; none is forked before the first request.
    pub fn new(max: usize, handler: Box<Handler>) -> Self {
        let (tx, rx) = mpsc::channel::<mpsc::Sender<Result<Worker, String>>>();
        std::thread::Builder::new()
            .name("semmap-query-workers".into())
            // a worker runs on a copy of this thread's stack: room for the deepest query
            // `sparql::check_complexity` lets through
            .stack_size(64 << 20)
            .spawn(move || {
                for reply in rx {
                    let _ = reply.send(fork_worker(&*handler));
                }
            })
            .expect("a thread for the query workers");
        Self {
            idle: Mutex::new((Vec::new(), 0)),
            returned: Condvar::new(),
            max: max.max(1),
            generation: AtomicU64::new(0),
            spawner: Mutex::new(tx),
        }
    }

    /// Workers forked before this call are retired (after an update: their store is stale).
    pub fn invalidate(&self) {
        self.generation.fetch_add(1, Ordering::SeqCst);
        let mut g = self.lock();
        for w in std::mem::take(&mut g.0) {
            retire(&mut g, w);
        }
        drop(g);
        self.returned.notify_all();
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Slots> {
        self.idle.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Sends `request` to a worker and returns its answer, or [`SparqlError::Cancelled`] when
    /// `deadline` passes first (waiting for a free worker included).
    pub fn run(&self, request: &[u8], deadline: Instant) -> Result<Answer, SparqlError> {
        let worker = self.acquire(deadline)?;
        let answer = write_frame(worker.to, request).then(|| read_frame(worker.from, deadline));
        match answer {
            Some(Ok(bytes)) => {
                self.release(worker);
                decode(&bytes)
            }
            Some(Err(Timeout)) => {
                self.discard(worker);
                Err(SparqlError::Cancelled)
            }
            // the worker died (its pipe closed): a new one is forked for the next query
            _ => {
                self.discard(worker);
                Err(SparqlError::Evaluation("the query's worker process ended without an answer".into()))
            }
        }
    }

    fn acquire(&self, deadline: Instant) -> Result<Worker, SparqlError> {
        let now = self.generation.load(Ordering::SeqCst);
        let mut g = self.lock();
        loop {
            while let Some(w) = g.0.pop() {
                if w.generation == now {
                    return Ok(w);
                }
                retire(&mut g, w);
            }
            if g.1 < self.max {
                g.1 += 1;
                drop(g);
                let forked = self.fork();
                return forked.map(|mut w| {
                    w.generation = now;
                    w
                });
            }
            let left = deadline.checked_duration_since(Instant::now()).ok_or(SparqlError::Cancelled)?;
            g = self.returned.wait_timeout(g, left).unwrap_or_else(|e| e.into_inner()).0;
        }
    }

    fn fork(&self) -> Result<Worker, SparqlError> {
        let (tx, rx) = mpsc::channel();
        let sent = self.spawner.lock().unwrap_or_else(|e| e.into_inner()).send(tx).is_ok();
        match rx.recv().ok().filter(|_| sent) {
            Some(Ok(w)) => Ok(w),
            other => {
                self.lock().1 -= 1;
                self.returned.notify_one();
                let why = match other {
                    Some(Err(e)) => e,
                    _ => "the pool's thread is gone".into(),
                };
                Err(SparqlError::Evaluation(format!("cannot start a process for the query: {why}")))
            }
        }
    }

    fn release(&self, w: Worker) {
        if w.generation == self.generation.load(Ordering::SeqCst) {
            self.lock().0.push(w);
            self.returned.notify_one();
        } else {
            self.discard(w);
        }
    }

    fn discard(&self, w: Worker) {
        retire(&mut self.lock(), w);
        self.returned.notify_one();
    }
}

impl Drop for Pool {
    fn drop(&mut self) {
        std::mem::take(&mut self.lock().0).into_iter().for_each(Worker::kill);
    }
}

/// Forks a worker that answers requests with `handler` until its request pipe closes.
fn fork_worker(handler: &Handler) -> Result<Worker, String> {
    let pipe = || {
        let mut fds = [0; 2];
        // SAFETY: pipe2 writes two descriptors into the array it is given.
        if unsafe { libc::pipe2(fds.as_mut_ptr(), libc::O_CLOEXEC) } != 0 {
            return Err(std::io::Error::last_os_error().to_string());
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
        let e = std::io::Error::last_os_error().to_string();
        // SAFETY: the parent's ends, closed once as no worker holds them.
        unsafe {
            libc::close(req_w);
            libc::close(ans_r);
        }
        return Err(e);
    }
    Ok(Worker { pid, to: req_w, from: ans_r, generation: 0 })
}

/// The worker's loop: a request in, an answer out, until the server closes the pipe.
fn serve_requests(from: i32, to: i32, handler: &Handler) -> ! {
    while let Ok(request) = read_frame(from, Instant::now() + std::time::Duration::from_secs(86_400 * 365)) {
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
    write_all(fd, &frame)
}

fn write_all(fd: i32, mut bytes: &[u8]) -> bool {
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

/// Why a frame did not arrive.
#[derive(Debug)]
enum FrameError {
    /// The deadline passed.
    Timeout,
    /// The other end closed or failed.
    Closed,
}
use FrameError::{Closed, Timeout};

fn read_frame(fd: i32, deadline: Instant) -> Result<Vec<u8>, FrameError> {
    let mut len = [0u8; 4];
    read_exact(fd, &mut len, deadline)?;
    let mut out = vec![0u8; u32::from_le_bytes(len) as usize];
    read_exact(fd, &mut out, deadline)?;
    Ok(out)
}

fn read_exact(fd: i32, mut buf: &mut [u8], deadline: Instant) -> Result<(), FrameError> {
    while !buf.is_empty() {
        let left = deadline.checked_duration_since(Instant::now()).ok_or(Timeout)?;
        let mut poll = libc::pollfd { fd, events: libc::POLLIN, revents: 0 };
        let ms = left.as_millis().clamp(1, i32::MAX as u128) as i32;
        // SAFETY: polls one descriptor described by a live struct.
        let ready = unsafe { libc::poll(&mut poll, 1, ms) };
        if ready <= 0 {
            if ready < 0 && std::io::Error::last_os_error().kind() != std::io::ErrorKind::Interrupted {
                return Err(Closed);
            }
            continue;
        }
        // SAFETY: reads into a live buffer of the given length.
        let n = unsafe { libc::read(fd, buf.as_mut_ptr().cast(), buf.len()) };
        if n < 0 && std::io::Error::last_os_error().kind() == std::io::ErrorKind::Interrupted {
            continue;
        }
        if n <= 0 {
            return Err(Closed);
        }
        buf = &mut buf[n as usize..];
    }
    Ok(())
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

    #[test]
    fn answers_and_errors_come_back_and_a_runaway_is_killed() {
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
        let a = pool.run(b"n\r\n3\r\n", soon()).unwrap();
        assert_eq!((a.body.as_slice(), a.rows, a.truncated, a.output), (&b"n\r\n3\r\n"[..], 1, true, Output::Table));
        let e = pool.run(b"fail", soon()).unwrap_err();
        assert!(matches!(e, SparqlError::Unsupported(ref m) if m == "no SERVICE"), "{e:?}");
        let t = Instant::now();
        let e = pool.run(b"spin", Instant::now() + Duration::from_millis(200)).unwrap_err();
        assert!(matches!(e, SparqlError::Cancelled), "{e:?}");
        assert!(t.elapsed() < Duration::from_secs(2), "{:?}", t.elapsed());
        // the killed worker is replaced; the pool never holds more than its two
        for i in 0..5u8 {
            assert_eq!(pool.run(&[i], soon()).unwrap().body, vec![i]);
        }
        assert!(pool.lock().1 <= 2);
        pool.invalidate();
        assert_eq!(pool.run(b"x", soon()).unwrap().body, b"x");
    }
}
