//! Output arrays whose memory goes back to a bounded pool when NumPy frees them, for the
//! next render or ray cast of the same size to fill: a loop of calls reuses its pages (as
//! malloc reuses a loop's small arrays) instead of the system handing out fresh zeroed ones,
//! one page fault per 4 KiB (0.52 s of system time for a 737 MB batch on a 2-vCPU VM).

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use numpy::ndarray::{ArrayViewD, IxDyn};
use numpy::PyArrayDyn;
use pyo3::prelude::*;

/// The most bytes the pool keeps by default: a 100-view batch of 640 x 480 depth, normal
/// and ids (737 MB) and a 1920 x 1080 ray cast's arrays (66 MB).
pub const DEFAULT_LIMIT: usize = 1 << 30;

/// The most bytes the pool keeps ([`set_limit`]).
static LIMIT: AtomicUsize = AtomicUsize::new(DEFAULT_LIMIT);

/// The buffers given back, oldest first.
static FREE: Mutex<Vec<Vec<u32>>> = Mutex::new(Vec::new());

fn bytes(v: &[Vec<u32>]) -> usize {
    v.iter().map(|b| 4 * b.capacity()).sum()
}

/// Keeps at most `limit` bytes from now on, freeing the oldest buffers beyond it; returns
/// the limit before.
pub fn set_limit(limit: usize) -> usize {
    let before = LIMIT.swap(limit, Ordering::Relaxed);
    let mut free = FREE.lock().unwrap_or_else(|e| e.into_inner());
    while bytes(&free) > limit {
        free.remove(0);
    }
    before
}

/// The bytes the pool holds now.
pub fn held() -> usize {
    bytes(&FREE.lock().unwrap_or_else(|e| e.into_inner()))
}

/// A pooled buffer of exactly `n` 4-byte values, holding what it held (the caller writes
/// every entry), if the pool has one.
pub fn reuse<T: bytemuck::Pod>(n: usize) -> Option<Vec<T>> {
    const { assert!(size_of::<T>() == 4 && align_of::<T>() == 4) };
    let mut free = FREE.lock().unwrap_or_else(|e| e.into_inner());
    let at = free.iter().rposition(|b| b.len() == n)?;
    Some(bytemuck::cast_vec(free.remove(at)))
}

/// Gives `v` back, freeing the oldest buffers beyond the limit (`v` itself when it alone is
/// beyond it).
fn give(v: Vec<u32>) {
    let limit = LIMIT.load(Ordering::Relaxed);
    if v.capacity() == 0 || 4 * v.capacity() > limit {
        return;
    }
    let mut free = FREE.lock().unwrap_or_else(|e| e.into_inner());
    free.push(v);
    while bytes(&free) > limit {
        free.remove(0);
    }
}

/// The owner of a NumPy array's memory: gives it back to the pool when NumPy frees it.
#[pyclass(module = "raylit._raylit", frozen)]
pub struct Pooled(Mutex<Vec<u32>>);

impl Drop for Pooled {
    fn drop(&mut self) {
        let v = self.0.get_mut().unwrap_or_else(|e| e.into_inner());
        give(std::mem::take(v));
    }
}

/// `v` as a NumPy array of `shape` (C order, writable), without a copy, its memory owned by
/// a [`Pooled`].
///
/// # Panics
/// If `shape` does not hold `v.len()` entries.
pub fn array<'py, T: numpy::Element + bytemuck::Pod>(
    py: Python<'py>,
    v: Vec<T>,
    shape: &[usize],
) -> PyResult<Bound<'py, PyArrayDyn<T>>> {
    assert_eq!(
        shape.iter().product::<usize>(),
        v.len(),
        "array: shape {shape:?}"
    );
    let mut v: Vec<u32> = bytemuck::cast_vec(v);
    let data = v.as_mut_ptr().cast::<T>();
    let owner = Bound::new(py, Pooled(Mutex::new(v)))?;
    // SAFETY: `data` points to `shape`'s entries, allocated by the `Vec` that `owner` holds
    // and never touches again until NumPy drops `owner` with the array (no reallocation).
    let view = unsafe { ArrayViewD::from_shape_ptr(IxDyn(shape), data.cast_const()) };
    Ok(unsafe { PyArrayDyn::borrow_from_array(&view, owner.into_any()) })
}
