//! The two-tier content-addressed cache: memory (kept across `watch` re-runs) and disk.

mod disk;
mod key;

pub use crate::files::{hash_file, hash_path, open_regular};
pub use disk::{CacheError, DiskCache, Entry, OutRecord, Stats, WrittenFile, MARKER};
pub use key::{node_key, params_bytes};

use crate::port::{Data, Hash};
use std::collections::HashMap;
use std::sync::Arc;

/// In-memory tier: entries by key and decoded values by content hash.
#[derive(Default)]
pub struct MemoryCache {
    entries: HashMap<Hash, Entry>,
    values: HashMap<String, Arc<Data>>,
}

impl MemoryCache {
    /// The entry for a key.
    pub fn entry(&self, key: &Hash) -> Option<&Entry> {
        self.entries.get(key)
    }
    /// A decoded value by its content hash.
    pub fn value(&self, hash: &str) -> Option<Arc<Data>> {
        self.values.get(hash).cloned()
    }
    /// Remembers an entry.
    pub fn put_entry(&mut self, key: Hash, e: Entry) {
        self.entries.insert(key, e);
    }
    /// Remembers a decoded value.
    pub fn put_value(&mut self, hash: String, v: Arc<Data>) {
        self.values.insert(hash, v);
    }
    /// Drops an entry.
    pub fn remove_entry(&mut self, key: &Hash) {
        self.entries.remove(key);
    }
}
