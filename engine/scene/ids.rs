//! Stable handles to a scene's meshes, materials, images, samplers, objects and lights.
//!
//! A [`Scene`](super::Scene) keeps its elements in plain vectors (what the passes index), and
//! beside each vector a table of generational slots: every element has an [`Id`] that stays
//! valid while the element is in the scene, whatever is added or removed around it, and is
//! never handed out again once the element is removed (its slot's generation moves on).
//! Removing an element by id renumbers every index that referred past it (objects' meshes and
//! materials, materials' images and samplers, the animation tables), and refuses, naming the
//! users, to remove an element something still uses.
//!
//! Elements pushed onto the vectors directly get ids the next time the scene is asked for one;
//! elements truncated off the end lose theirs. An element removed from the middle of a vector
//! directly shifts the ids of those after it: remove by id instead.

use std::marker::PhantomData;
use std::sync::atomic::{AtomicU64, Ordering};

/// A stable handle to an element of a [`Scene`](super::Scene) list (`T`: the element type).
pub struct Id<T> {
    slot: u32,
    generation: u32,
    kind: PhantomData<fn() -> T>,
}

impl<T> Id<T> {
    /// The slot and the generation (for logs and maps keyed outside the scene).
    pub fn to_raw(self) -> (u32, u32) {
        (self.slot, self.generation)
    }
}

// Derived impls would require `T: Clone` etc.; an id is two integers whatever it names.
impl<T> Clone for Id<T> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<T> Copy for Id<T> {}
impl<T> PartialEq for Id<T> {
    fn eq(&self, other: &Self) -> bool {
        (self.slot, self.generation) == (other.slot, other.generation)
    }
}
impl<T> Eq for Id<T> {}
impl<T> std::hash::Hash for Id<T> {
    fn hash<H: std::hash::Hasher>(&self, state: &mut H) {
        (self.slot, self.generation).hash(state);
    }
}
impl<T> std::fmt::Debug for Id<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let name = std::any::type_name::<T>().rsplit("::").next().unwrap_or("?");
        write!(f, "{name}#{}v{}", self.slot, self.generation)
    }
}

/// A mesh's id.
pub type MeshId = Id<super::Mesh>;
/// A material's id.
pub type MaterialId = Id<super::Material>;
/// An image's id.
pub type ImageId = Id<super::ImageData>;
/// A sampler's id.
pub type SamplerId = Id<super::SamplerInfo>;
/// A placed object's id.
pub type ObjectId = Id<super::Object>;
/// A light's id.
pub type LightId = Id<super::Light>;

/// Revisions of edited elements: unique across every scene of the process, so that the GPU's
/// copy of an element edited in place is known to be stale.
static REVISION: AtomicU64 = AtomicU64::new(1);

/// The slots of one list.
#[derive(Debug, Clone, Default)]
pub(crate) struct Slots {
    /// Per position in the list: its slot, and the revision of its data (0: as added).
    at: Vec<(u32, u64)>,
    /// Per slot: its generation and its element's position (None: free).
    slots: Vec<(u32, Option<u32>)>,
    /// Free slots.
    free: Vec<u32>,
}

impl Slots {
    /// Follows direct edits of a list now `len` long: elements pushed get slots, elements
    /// truncated lose theirs.
    pub(crate) fn sync(&mut self, len: usize) {
        while self.at.len() > len {
            let (slot, _) = self.at.pop().expect("longer than len");
            self.release(slot);
        }
        while self.at.len() < len {
            let slot = match self.free.pop() {
                Some(s) => s,
                None => {
                    self.slots.push((0, None));
                    (self.slots.len() - 1) as u32
                }
            };
            self.slots[slot as usize].1 = Some(self.at.len() as u32);
            self.at.push((slot, 0));
        }
    }

    fn release(&mut self, slot: u32) {
        let s = &mut self.slots[slot as usize];
        s.0 = s.0.wrapping_add(1);
        s.1 = None;
        self.free.push(slot);
    }

    /// The id of the element at `pos` (the list `len` long).
    pub(crate) fn id<T>(&mut self, pos: usize, len: usize) -> Option<Id<T>> {
        self.sync(len);
        let &(slot, _) = self.at.get(pos)?;
        Some(Id {
            slot,
            generation: self.slots[slot as usize].0,
            kind: PhantomData,
        })
    }

    /// Where `id`'s element is in the list (`len` long), if it is still there.
    pub(crate) fn position<T>(&self, id: Id<T>, len: usize) -> Option<usize> {
        let &(generation, pos) = self.slots.get(id.slot as usize)?;
        let pos = pos? as usize;
        (generation == id.generation && pos < len && self.at.get(pos).map(|a| a.0) == Some(id.slot))
            .then_some(pos)
    }

    /// Forgets the element at `pos` (removed from the list): later elements move down one.
    pub(crate) fn remove(&mut self, pos: usize) {
        let (slot, _) = self.at.remove(pos);
        self.release(slot);
        for (p, &(slot, _)) in self.at.iter().enumerate().skip(pos) {
            self.slots[slot as usize].1 = Some(p as u32);
        }
    }

    /// Marks the element at `pos` as edited in place.
    pub(crate) fn touch(&mut self, pos: usize) {
        if let Some(a) = self.at.get_mut(pos) {
            a.1 = REVISION.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// The revision of the element at `pos` (0 until it is edited through its id).
    pub(crate) fn revision(&self, pos: usize) -> u64 {
        self.at.get(pos).map_or(0, |a| a.1)
    }
}

/// The slots of every list of a scene ([`Scene::ids`](super::Scene::ids)): opaque.
#[derive(Debug, Clone, Default)]
pub struct Registry {
    pub(crate) meshes: Slots,
    pub(crate) materials: Slots,
    pub(crate) images: Slots,
    pub(crate) samplers: Slots,
    pub(crate) objects: Slots,
    pub(crate) lights: Slots,
}

/// Ids are bookkeeping, not content: two scenes holding the same elements are equal whatever ids
/// they handed out.
impl PartialEq for Registry {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_survive_removals_around_them_and_are_never_reused() {
        let mut s = Slots::default();
        let ids: Vec<Id<u8>> = (0..4).map(|p| s.id(p, 4).unwrap()).collect();
        assert_eq!(s.position(ids[2], 4), Some(2));
        s.remove(1);
        assert_eq!(s.position(ids[1], 3), None, "a removed id is dead");
        assert_eq!(s.position(ids[2], 3), Some(1), "later ids follow their element");
        assert_eq!(s.position(ids[0], 3), Some(0));
        // A new element may take the freed slot, never the old id.
        let new: Id<u8> = s.id(3, 4).unwrap();
        assert_ne!(new, ids[1]);
        assert_eq!(s.position(ids[1], 4), None);
        assert_eq!(s.position(new, 4), Some(3));
        // Truncation frees the tail's ids.
        s.sync(2);
        assert_eq!(s.position(new, 2), None);
        assert_eq!(s.position(ids[3], 2), None);
        assert_eq!(s.position(ids[2], 2), Some(1));
    }

    #[test]
    fn touching_gives_a_fresh_revision() {
        let mut s = Slots::default();
        s.sync(2);
        assert_eq!(s.revision(0), 0);
        s.touch(0);
        let r = s.revision(0);
        s.touch(0);
        assert!(s.revision(0) > r && r > 0);
        assert_eq!(s.revision(1), 0);
    }
}
