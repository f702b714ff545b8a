//! [`Store`]: the slot map behind [`Meshes`](crate::Meshes) and
//! [`Textures`](crate::Textures).
//!
//! A store hands out a handle for every value added. Removing a value frees
//! its slot for reuse and bumps the slot's generation, so an old handle to it
//! never finds the value that takes its place. The renderer mirrors every
//! store slot by slot: it uploads what was added and frees the GPU memory of
//! what was removed, the first frame after the change, and does nothing on a
//! frame when the store's [`revision`](Store::revision) did not move.
//!
//! ```
//! use lantern::{Mesh, Meshes};
//!
//! let mut meshes = Meshes::default();
//! let cube = meshes.add(Mesh::cube(1.0));
//! assert!(meshes.get(cube).is_some());
//! assert!(meshes.remove(cube).is_some());
//! assert!(meshes.get(cube).is_none());
//! // The slot is reused, but the old handle still misses.
//! let sphere = meshes.add(Mesh::uv_sphere(1.0, 8, 4));
//! assert_eq!(sphere.index(), cube.index());
//! assert!(meshes.get(cube).is_none());
//! assert!(meshes.get(sphere).is_some());
//! ```

use bevy_ecs::prelude::Resource;
use std::marker::PhantomData;
use std::sync::atomic::{AtomicU64, Ordering};

/// A typed handle into a [`Store`]: a slot index and that slot's generation.
pub trait StoreHandle: Copy {
    /// The handle of slot `index` at `generation`.
    fn from_parts(index: u32, generation: u32) -> Self;
    /// The slot index.
    fn index(self) -> u32;
    /// The slot's generation when the handle was made.
    fn generation(self) -> u32;
}

/// Defines a handle type for a [`Store`] (the attributes come first).
macro_rules! store_handle {
    ($(#[$meta:meta])* $name:ident) => {
        $(#[$meta])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub struct $name {
            index: u32,
            generation: u32,
        }

        impl $name {
            /// The slot index (reused after a removal).
            pub fn index(self) -> u32 {
                self.index
            }

            /// The slot's generation when this handle was made.
            pub fn generation(self) -> u32 {
                self.generation
            }
        }

        impl $crate::store::StoreHandle for $name {
            fn from_parts(index: u32, generation: u32) -> Self {
                Self { index, generation }
            }
            fn index(self) -> u32 {
                self.index
            }
            fn generation(self) -> u32 {
                self.generation
            }
        }
    };
}
pub(crate) use store_handle;

#[derive(Debug)]
struct Slot<T> {
    generation: u32,
    value: Option<T>,
}

/// Values behind generational handles, with removal. See the module docs.
#[derive(Resource, Debug)]
pub struct Store<T: Send + Sync + 'static, H: StoreHandle + Send + Sync + 'static> {
    slots: Vec<Slot<T>>,
    free: Vec<u32>,
    len: usize,
    id: u64,
    revision: u64,
    _handle: PhantomData<fn() -> H>,
}

/// Tells stores apart, so a renderer fed a different store starts over.
static NEXT_STORE_ID: AtomicU64 = AtomicU64::new(1);

impl<T: Send + Sync + 'static, H: StoreHandle + Send + Sync + 'static> Default for Store<T, H> {
    fn default() -> Self {
        Self {
            slots: Vec::new(),
            free: Vec::new(),
            len: 0,
            id: NEXT_STORE_ID.fetch_add(1, Ordering::Relaxed),
            revision: 0,
            _handle: PhantomData,
        }
    }
}

impl<T: Send + Sync + 'static, H: StoreHandle + Send + Sync + 'static> Store<T, H> {
    /// Stores a value and returns its handle. Reuses a freed slot if there is one.
    pub fn add(&mut self, value: T) -> H {
        self.revision += 1;
        self.len += 1;
        if let Some(index) = self.free.pop() {
            let slot = &mut self.slots[index as usize];
            slot.value = Some(value);
            return H::from_parts(index, slot.generation);
        }
        self.slots.push(Slot {
            generation: 0,
            value: Some(value),
        });
        H::from_parts(self.slots.len() as u32 - 1, 0)
    }

    /// Removes and returns the value behind a handle (`None` if it was already
    /// removed). The GPU copy is freed by the renderer on its next sync.
    pub fn remove(&mut self, handle: H) -> Option<T> {
        let slot = self.slots.get_mut(handle.index() as usize)?;
        if slot.generation != handle.generation() {
            return None;
        }
        let value = slot.value.take()?;
        // A slot whose generation would wrap is retired instead of reused.
        match slot.generation.checked_add(1) {
            Some(g) => {
                slot.generation = g;
                self.free.push(handle.index());
            }
            None => slot.generation = u32::MAX,
        }
        self.len -= 1;
        self.revision += 1;
        Some(value)
    }

    /// The value behind a handle, if it is still stored.
    pub fn get(&self, handle: H) -> Option<&T> {
        let slot = self.slots.get(handle.index() as usize)?;
        (slot.generation == handle.generation())
            .then_some(slot.value.as_ref())
            .flatten()
    }

    /// Number of stored values.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no value is stored.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Number of slots, live or free: one more than the largest index handed out.
    pub fn slot_count(&self) -> usize {
        self.slots.len()
    }

    /// Slot `index`: its handle and value, or `None` when the slot is free.
    pub fn slot(&self, index: usize) -> Option<(H, &T)> {
        let slot = self.slots.get(index)?;
        let value = slot.value.as_ref()?;
        Some((H::from_parts(index as u32, slot.generation), value))
    }

    /// Every stored value with its handle, in slot order.
    pub fn iter(&self) -> impl Iterator<Item = (H, &T)> {
        (0..self.slots.len()).filter_map(|i| self.slot(i))
    }

    /// `(store identity, revision)`: changes whenever a value is added or
    /// removed, so a mirror can skip a store that did not change.
    pub fn revision(&self) -> (u64, u64) {
        (self.id, self.revision)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    store_handle!(
        /// A test handle.
        H
    );

    #[test]
    fn handles_survive_reuse_of_their_slot() {
        let mut s = Store::<u32, H>::default();
        let a = s.add(1);
        let b = s.add(2);
        assert_eq!((s.len(), s.slot_count()), (2, 2));
        let before = s.revision();
        assert_eq!(s.remove(a), Some(1));
        assert_ne!(s.revision(), before);
        assert_eq!(s.remove(a), None, "a second removal finds nothing");
        let c = s.add(3);
        assert_eq!(c.index(), a.index(), "the freed slot is reused");
        assert_eq!(c.generation(), a.generation() + 1);
        assert_eq!(s.get(a), None, "the old handle misses the new value");
        assert_eq!((s.get(b), s.get(c)), (Some(&2), Some(&3)));
        assert_eq!(s.iter().map(|(_, v)| *v).collect::<Vec<_>>(), vec![3, 2]);
        assert_eq!(s.slot_count(), 2, "no slot was added");
    }

    #[test]
    fn slot_count_stays_flat_under_churn() {
        let mut s = Store::<Vec<u8>, H>::default();
        let keep = s.add(vec![0]);
        for i in 0..10_000u32 {
            let h = s.add(vec![i as u8; 16]);
            assert_eq!(s.get(h).map(|v| v.len()), Some(16));
            assert!(s.remove(h).is_some());
        }
        assert_eq!((s.len(), s.slot_count()), (1, 2));
        assert!(s.get(keep).is_some());
    }

    #[test]
    fn two_stores_have_different_identities() {
        let (a, b) = (Store::<u8, H>::default(), Store::<u8, H>::default());
        assert_ne!(a.revision(), b.revision());
    }
}
