//! Progress reporting without a UI dependency: libraries call a [`Progress`]; the command line
//! draws it (a progress bar on stderr), tests pass [`NoProgress`].

/// Receiver of a long stage's progress. Calls may come from several threads.
pub trait Progress: Sync {
    /// The stage has `total` steps; the position restarts at 0.
    fn start(&self, total: u64) {
        let _ = total;
    }
    /// `n` more steps are done.
    fn advance(&self, n: u64) {
        let _ = n;
    }
    /// A short status line (for example the current loss).
    fn message(&self, text: &str) {
        let _ = text;
    }
}

/// Reports nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoProgress;

impl Progress for NoProgress {}
