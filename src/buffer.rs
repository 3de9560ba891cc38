//! A frame's per-particle column: owned by Rust, or borrowed from a buffer another runtime owns
//! (a NumPy array), so that the Python package analyses arrays without copying them.

use std::fmt;
use std::ops::{Deref, DerefMut};
use std::sync::Arc;

/// A contiguous `[T]` that is either a `Vec<T>` or memory kept alive by `owner`.
///
/// Reading derefs to the slice either way. Writing (`DerefMut`) first copies borrowed memory
/// into a `Vec` of its own (copy on write), so a borrowed buffer is never written through.
pub struct Buffer<T> {
    inner: Inner<T>,
}

enum Inner<T> {
    Owned(Vec<T>),
    Borrowed {
        ptr: *const T,
        len: usize,
        /// Keeps the memory alive (e.g. a reference to the NumPy array).
        _owner: Arc<dyn Send + Sync>,
    },
}

// SAFETY: the borrowed memory is only read (writes copy first), and its owner is Send + Sync.
unsafe impl<T: Send + Sync> Send for Buffer<T> {}
unsafe impl<T: Send + Sync> Sync for Buffer<T> {}

impl<T> Buffer<T> {
    /// Borrows `len` elements at `ptr`, kept alive by `owner`.
    ///
    /// # Safety
    /// `ptr` must be valid, aligned and initialised for `len` reads of `T` for as long as
    /// `owner` lives, and nothing may write to that memory while this buffer or a clone of it
    /// is in use.
    pub unsafe fn borrowed(ptr: *const T, len: usize, owner: Arc<dyn Send + Sync>) -> Self {
        Buffer {
            inner: Inner::Borrowed {
                ptr,
                len,
                _owner: owner,
            },
        }
    }

    /// Whether the elements live in memory this buffer borrows (not copied).
    pub fn is_borrowed(&self) -> bool {
        matches!(self.inner, Inner::Borrowed { .. })
    }

    /// The elements as a `Vec`, moved out when owned, copied when borrowed.
    pub fn into_vec(self) -> Vec<T>
    where
        T: Clone,
    {
        match self.inner {
            Inner::Owned(v) => v,
            Inner::Borrowed { .. } => self.deref().to_vec(),
        }
    }
}

impl<T> Deref for Buffer<T> {
    type Target = [T];
    fn deref(&self) -> &[T] {
        match &self.inner {
            Inner::Owned(v) => v,
            // SAFETY: guaranteed by the contract of `Buffer::borrowed`.
            Inner::Borrowed { ptr, len, .. } => unsafe { std::slice::from_raw_parts(*ptr, *len) },
        }
    }
}

impl<T: Clone> Buffer<T> {
    /// The elements as a `Vec` of this buffer's own, copied first when borrowed.
    pub fn to_mut(&mut self) -> &mut Vec<T> {
        if let Inner::Borrowed { .. } = self.inner {
            self.inner = Inner::Owned(self.deref().to_vec());
        }
        match &mut self.inner {
            Inner::Owned(v) => v,
            Inner::Borrowed { .. } => unreachable!("made owned above"),
        }
    }

    pub fn push(&mut self, value: T) {
        self.to_mut().push(value);
    }
}

impl<T: Clone> DerefMut for Buffer<T> {
    fn deref_mut(&mut self) -> &mut [T] {
        self.to_mut()
    }
}

impl<T: Clone> Clone for Buffer<T> {
    /// Owned buffers are copied; borrowed ones share the borrowed memory.
    fn clone(&self) -> Self {
        match &self.inner {
            Inner::Owned(v) => Buffer {
                inner: Inner::Owned(v.clone()),
            },
            Inner::Borrowed { ptr, len, _owner } => Buffer {
                inner: Inner::Borrowed {
                    ptr: *ptr,
                    len: *len,
                    _owner: _owner.clone(),
                },
            },
        }
    }
}

impl<T> From<Vec<T>> for Buffer<T> {
    fn from(v: Vec<T>) -> Self {
        Buffer {
            inner: Inner::Owned(v),
        }
    }
}

impl<T> FromIterator<T> for Buffer<T> {
    fn from_iter<I: IntoIterator<Item = T>>(iter: I) -> Self {
        Vec::from_iter(iter).into()
    }
}

impl<'a, T> IntoIterator for &'a Buffer<T> {
    type Item = &'a T;
    type IntoIter = std::slice::Iter<'a, T>;
    fn into_iter(self) -> Self::IntoIter {
        self.deref().iter()
    }
}

impl<T> Default for Buffer<T> {
    fn default() -> Self {
        Vec::new().into()
    }
}

impl<T: fmt::Debug> fmt::Debug for Buffer<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.deref().fmt(f)
    }
}

impl<T: PartialEq> PartialEq for Buffer<T> {
    fn eq(&self, other: &Self) -> bool {
        self.deref() == other.deref()
    }
}

impl<T: PartialEq> PartialEq<Vec<T>> for Buffer<T> {
    fn eq(&self, other: &Vec<T>) -> bool {
        self.deref() == other.as_slice()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn borrowed_memory_is_read_in_place_and_copied_on_write() {
        let data: Arc<Vec<f64>> = Arc::new(vec![1.0, 2.0, 3.0]);
        let owner: Arc<dyn Send + Sync> = data.clone();
        let mut b = unsafe { Buffer::borrowed(data.as_ptr(), data.len(), owner) };
        assert!(b.is_borrowed());
        assert_eq!(b.as_ptr(), data.as_ptr(), "no copy on read");
        let c = b.clone();
        assert_eq!(c.as_ptr(), data.as_ptr(), "clones share");
        b[0] = 9.0;
        assert!(!b.is_borrowed());
        assert_eq!(&*b, &[9.0, 2.0, 3.0]);
        assert_eq!(
            &**data,
            &[1.0, 2.0, 3.0],
            "the borrowed memory is untouched"
        );
        assert_eq!(c.into_vec(), vec![1.0, 2.0, 3.0]);
    }
}
