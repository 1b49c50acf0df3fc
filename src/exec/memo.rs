//! The engine's memo of expensive intermediates that are not port values (a factorised
//! stiffness matrix): keyed by a content hash like any cache entry, held in memory for the
//! engine's lifetime (kept across `watch` re-runs), shared by nodes that need the same one.

use crate::port::Hash;
use std::any::Any;
use std::sync::{Arc, Mutex};

type Slot = Arc<Mutex<Option<Arc<dyn Any + Send + Sync>>>>;

/// Memoised values by key, most recent last; at most `capacity` are kept.
pub struct Memo {
    slots: Mutex<Vec<(Hash, Slot)>>,
    capacity: usize,
}

impl Default for Memo {
    fn default() -> Self {
        Self { slots: Mutex::new(vec![]), capacity: 4 }
    }
}

impl Memo {
    /// The value for `key`, computing it with `f` when absent; a second caller asking for the
    /// same key meanwhile waits instead of computing it again. Returns whether it was reused.
    pub fn get_or_try_insert<T: Any + Send + Sync, E>(
        &self,
        key: Hash,
        f: impl FnOnce() -> Result<T, E>,
    ) -> Result<(Arc<T>, bool), E> {
        let slot = {
            let mut s = self.slots.lock().unwrap_or_else(|p| p.into_inner());
            match s.iter().position(|(k, _)| *k == key) {
                Some(i) => {
                    let e = s.remove(i);
                    let slot = e.1.clone();
                    s.push(e);
                    slot
                }
                None => {
                    let slot = Slot::default();
                    s.push((key, slot.clone()));
                    if s.len() > self.capacity {
                        s.remove(0);
                    }
                    slot
                }
            }
        };
        let mut guard = slot.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(v) = guard.as_ref().and_then(|v| v.clone().downcast::<T>().ok()) {
            return Ok((v, true));
        }
        let v = Arc::new(f()?);
        *guard = Some(v.clone());
        Ok((v, false))
    }
    /// Whether a value for `key` is held (for `explain`).
    pub fn contains(&self, key: &Hash) -> bool {
        let s = self.slots.lock().unwrap_or_else(|p| p.into_inner());
        s.iter().any(|(k, slot)| k == key && slot.lock().map(|g| g.is_some()).unwrap_or(false))
    }
}

/// A node's access to the memo: the same calls, with the keys it used recorded (so `explain`
/// can say whether a re-run finds its factorisation in memory).
#[derive(Clone, Copy)]
pub struct MemoUse<'a> {
    /// The engine's memo.
    pub memo: &'a Memo,
    /// Keys this node asked for.
    pub used: &'a Mutex<Vec<Hash>>,
}

impl MemoUse<'_> {
    /// See [`Memo::get_or_try_insert`].
    pub fn get_or_try_insert<T: Any + Send + Sync, E>(
        &self,
        key: Hash,
        f: impl FnOnce() -> Result<T, E>,
    ) -> Result<(Arc<T>, bool), E> {
        if let Ok(mut u) = self.used.lock() {
            u.push(key);
        }
        self.memo.get_or_try_insert(key, f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn computes_once_and_evicts_the_oldest() {
        let m = Memo { capacity: 2, ..Default::default() };
        let (a, reused) = m.get_or_try_insert::<u32, ()>([1; 32], || Ok(7)).unwrap();
        assert_eq!((*a, reused), (7, false));
        let (a, reused) = m.get_or_try_insert::<u32, ()>([1; 32], || panic!("must not recompute")).unwrap();
        assert_eq!((*a, reused), (7, true));
        m.get_or_try_insert::<u32, ()>([2; 32], || Ok(8)).unwrap();
        m.get_or_try_insert::<u32, ()>([3; 32], || Ok(9)).unwrap();
        assert!(!m.contains(&[1; 32]) && m.contains(&[3; 32]));
        assert!(m.get_or_try_insert::<u32, &str>([4; 32], || Err("no")).is_err());
        assert!(!m.contains(&[4; 32]), "a failed computation leaves nothing behind");
    }
}
