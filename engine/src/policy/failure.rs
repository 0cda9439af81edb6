//! Why a policy stopped deciding.

use std::error::Error;
use std::fmt;
use std::sync::Arc;

/// The error that stopped a policy (for example a strict cassette replay that found no
/// recorded reply, or a server that stayed down), kept whole: its type survives the trip
/// through `dyn Policy`, so a caller can [`PolicyFailure::downcast_ref`] it to the error of the
/// crate that raised it, and [`Error::source`] walks its causes. Shown as the error itself.
#[derive(Clone)]
pub struct PolicyFailure(Arc<dyn Error + Send + Sync + 'static>);

impl PolicyFailure {
    /// Wraps the error that stopped the policy.
    pub fn new(error: impl Error + Send + Sync + 'static) -> PolicyFailure {
        PolicyFailure(Arc::new(error))
    }

    /// The error, as the crate that raised it typed it, if it is a `T`.
    pub fn downcast_ref<T: Error + 'static>(&self) -> Option<&T> {
        self.0.downcast_ref::<T>()
    }
}

impl fmt::Display for PolicyFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(&self.0, f)
    }
}

impl fmt::Debug for PolicyFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(&self.0, f)
    }
}

impl Error for PolicyFailure {
    fn source(&self) -> Option<&(dyn Error + 'static)> {
        self.0.source()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, PartialEq)]
    struct Down(u16);

    impl fmt::Display for Down {
        fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            write!(f, "server down ({})", self.0)
        }
    }

    impl Error for Down {}

    #[test]
    fn the_error_keeps_its_type_and_its_words() {
        let failure = PolicyFailure::new(Down(503));
        assert_eq!(failure.to_string(), "server down (503)");
        assert_eq!(failure.downcast_ref::<Down>(), Some(&Down(503)));
        assert!(failure.downcast_ref::<std::io::Error>().is_none());
    }
}
