//! A copy-on-write component: agents that hold the same state (a belief, a device's fixed
//! parameters) hold one copy (`Arc`), and writing through the handle copies a shared state
//! first, so no agent ever changes another's.

use std::ops::{Deref, DerefMut};
use std::sync::Arc;

/// A state of type `T` shared by every agent that holds the same handle.
#[derive(bevy_ecs::component::Component, Debug, Clone, Default)]
pub struct Shared<T: Clone + Send + Sync + 'static>(Arc<T>);

impl<T: Clone + Send + Sync + 'static> Shared<T> {
    /// A new state, held by this handle alone until it is cloned.
    pub fn new(state: T) -> Self {
        Self(Arc::new(state))
    }

    /// Whether another handle holds this copy. `false` is exact on any number of threads: a
    /// handle cloned or dropped elsewhere is one that exists, so the count is at least 2 while
    /// it does.
    pub fn is_shared(&self) -> bool {
        Arc::strong_count(&self.0) > 1
    }

    /// Whether `self` and `other` are one shared copy.
    pub fn shares(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
    }
}

impl<T: Clone + Send + Sync + 'static> Deref for Shared<T> {
    type Target = T;
    fn deref(&self) -> &T {
        &self.0
    }
}

impl<T: Clone + Send + Sync + 'static> DerefMut for Shared<T> {
    /// Copies the state first if another agent shares it.
    fn deref_mut(&mut self) -> &mut T {
        Arc::make_mut(&mut self.0)
    }
}
