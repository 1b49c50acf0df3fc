//! Bulk (de)serialisation of plain numeric arrays for binary formats.
//!
//! The engine hashes and caches every output as bincode; element-by-element encoding of a CT's
//! 6 M samples or a basis's 5 M displacements cost a third of a second per value (and as much to
//! read back in the next process). In a binary format these arrays are written as one byte
//! string (little-endian, as on every target Faceflow builds for); human-readable formats (JSON,
//! RON) keep the ordinary sequence of numbers. Used as `#[serde(with = "…::pod::vec")]`.

use bytemuck::Pod;
use serde::de::{Deserializer, Error as _, SeqAccess, Visitor};
use serde::ser::Serializer;
use serde::{Deserialize, Serialize};
use std::marker::PhantomData;

/// Checks at compile time that the platform stores numbers little-endian (the cache's layout).
const _: () = assert!(cfg!(target_endian = "little"), "the cache encoding assumes a little-endian platform");

/// Accepts a byte string (binary formats) or a sequence of elements (others).
struct PodVisitor<T>(PhantomData<T>);

impl<'de, T: Pod + Deserialize<'de>> Visitor<'de> for PodVisitor<T> {
    type Value = Vec<T>;

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(f, "a byte string of {}-byte elements", std::mem::size_of::<T>())
    }

    fn visit_bytes<E: serde::de::Error>(self, bytes: &[u8]) -> Result<Vec<T>, E> {
        let size = std::mem::size_of::<T>();
        if size == 0 || !bytes.len().is_multiple_of(size) {
            return Err(E::custom(format!("{} bytes are not a whole number of {size}-byte elements", bytes.len())));
        }
        Ok(bytemuck::pod_collect_to_vec(bytes))
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<T>, A::Error> {
        let mut out = Vec::with_capacity(seq.size_hint().unwrap_or(0).min(1 << 20));
        while let Some(v) = seq.next_element()? {
            out.push(v);
        }
        Ok(out)
    }
}

/// `Vec<T>` of plain numbers.
pub mod vec {
    use super::*;

    /// Writes the elements as one byte string (binary formats) or a sequence (others).
    pub fn serialize<S: Serializer, T: Pod + Serialize>(v: &[T], s: S) -> Result<S::Ok, S::Error> {
        if s.is_human_readable() {
            v.serialize(s)
        } else {
            s.serialize_bytes(bytemuck::cast_slice(v))
        }
    }

    /// Reads what [`serialize`] wrote.
    pub fn deserialize<'de, D: Deserializer<'de>, T: Pod + Deserialize<'de>>(d: D) -> Result<Vec<T>, D::Error> {
        if d.is_human_readable() {
            Vec::<T>::deserialize(d)
        } else {
            d.deserialize_byte_buf(PodVisitor(PhantomData))
        }
    }
}

/// `Option<Vec<T>>` of plain numbers.
pub mod opt_vec {
    use super::*;

    /// Bulk wrapper for one vector.
    struct Bulk<'a, T>(&'a [T]);
    impl<T: Pod + Serialize> Serialize for Bulk<'_, T> {
        fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            super::vec::serialize(self.0, s)
        }
    }
    /// Owned counterpart of [`Bulk`] for reading.
    struct Owned<T>(Vec<T>);
    impl<'de, T: Pod + Deserialize<'de>> Deserialize<'de> for Owned<T> {
        fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
            super::vec::deserialize(d).map(Owned)
        }
    }

    /// Writes `None` or the bulk vector.
    pub fn serialize<S: Serializer, T: Pod + Serialize>(v: &Option<Vec<T>>, s: S) -> Result<S::Ok, S::Error> {
        v.as_deref().map(Bulk).serialize(s)
    }

    /// Reads what [`serialize`] wrote.
    pub fn deserialize<'de, D: Deserializer<'de>, T: Pod + Deserialize<'de>>(d: D) -> Result<Option<Vec<T>>, D::Error> {
        Ok(Option::<Owned<T>>::deserialize(d)?.map(|o| o.0))
    }
}

/// `BTreeMap<String, Vec<f64>>` (named per-vertex attributes).
pub mod map_vec {
    use super::*;
    use std::collections::BTreeMap;

    /// Writes each value as a bulk vector.
    pub fn serialize<S: Serializer>(m: &BTreeMap<String, Vec<f64>>, s: S) -> Result<S::Ok, S::Error> {
        if s.is_human_readable() {
            m.serialize(s)
        } else {
            let pairs: Vec<(&str, &[u8])> =
                m.iter().map(|(k, v)| (k.as_str(), bytemuck::cast_slice::<f64, u8>(v))).collect();
            s.collect_seq(pairs.iter().map(|(k, v)| (k, serde_bytes_ref(v))))
        }
    }

    /// Reads what [`serialize`] wrote.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<BTreeMap<String, Vec<f64>>, D::Error> {
        if d.is_human_readable() {
            BTreeMap::deserialize(d)
        } else {
            let pairs: Vec<(String, Bytes)> = Vec::deserialize(d)?;
            pairs
                .into_iter()
                .map(|(k, b)| PodVisitor::<f64>(PhantomData).visit_bytes::<D::Error>(&b.0).map(|v| (k, v)))
                .collect::<Result<_, _>>()
                .map_err(D::Error::custom)
        }
    }

    /// A byte string written as such.
    struct BytesRef<'a>(&'a [u8]);
    impl Serialize for BytesRef<'_> {
        fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            s.serialize_bytes(self.0)
        }
    }
    fn serde_bytes_ref(b: &[u8]) -> BytesRef<'_> {
        BytesRef(b)
    }

    /// An owned byte string read as such.
    struct Bytes(Vec<u8>);
    impl<'de> Deserialize<'de> for Bytes {
        fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
            super::vec::deserialize::<D, u8>(d).map(Bytes)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    struct Sample {
        #[serde(with = "vec")]
        a: Vec<[f64; 3]>,
        #[serde(with = "vec")]
        b: Vec<i16>,
        #[serde(with = "opt_vec")]
        c: Option<Vec<[f32; 2]>>,
        #[serde(with = "opt_vec")]
        d: Option<Vec<u8>>,
        #[serde(with = "map_vec")]
        e: BTreeMap<String, Vec<f64>>,
        tail: u32,
    }

    fn sample() -> Sample {
        Sample {
            a: vec![[1.0, -2.5, f64::MAX], [0.0, 1e-300, -0.0]],
            b: vec![-1024, 3071, 0],
            c: Some(vec![[0.5, 0.25]]),
            d: None,
            e: BTreeMap::from([("error_mm".to_string(), vec![1.5, -2.0]), ("empty".to_string(), vec![])]),
            tail: 7,
        }
    }

    #[test]
    fn binary_encoding_round_trips_and_is_the_raw_bytes() {
        let s = sample();
        let bytes = bincode::serialize(&s).unwrap();
        assert_eq!(bincode::deserialize::<Sample>(&bytes).unwrap(), s);
        // `a` is a length (u64) and its 48 bytes, as written in memory.
        assert_eq!(&bytes[..8], &48u64.to_le_bytes());
        assert_eq!(&bytes[8..16], &1.0f64.to_le_bytes());
    }

    #[test]
    fn human_readable_formats_keep_numbers() {
        let s = sample();
        let json = serde_json::to_string(&s).unwrap();
        assert!(json.contains("[-1024,3071,0]"), "{json}");
        assert_eq!(serde_json::from_str::<Sample>(&json).unwrap(), s);
    }

    #[test]
    fn a_truncated_array_is_an_error_not_a_panic() {
        let mut bytes = bincode::serialize(&sample()).unwrap();
        // Claim 47 bytes for `a`: not a whole number of 24-byte elements.
        bytes[..8].copy_from_slice(&47u64.to_le_bytes());
        assert!(bincode::deserialize::<Sample>(&bytes).is_err());
    }
}
