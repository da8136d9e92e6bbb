//! The three views' roles (pose source, shape source, result) and values kept per view.

/// The three views, left to right (the discriminants are their slots in [`PerRole`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Role {
    /// a: whose pose is taken.
    Pose,
    /// b: whose body is kept.
    Shape,
    /// b in a's pose.
    Result,
}

impl Role {
    /// Left to right.
    pub const ALL: [Role; 3] = [Role::Pose, Role::Shape, Role::Result];

    /// The view's title.
    pub fn title(self) -> &'static str {
        match self {
            Role::Pose => "pose source (a)",
            Role::Shape => "shape source (b)",
            Role::Result => "result (b in a's pose)",
        }
    }
}

/// One value per view, indexed by [`Role`]: the one mapping from a view's role to its slot.
///
/// ```
/// use iep_viewer::role::{PerRole, Role};
/// let mut titles = PerRole::from_fn(Role::title);
/// titles[Role::Result] = "result";
/// assert_eq!(titles.iter().map(|(_, t)| *t).last(), Some("result"));
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PerRole<T>([T; 3]);

impl<T> PerRole<T> {
    /// `f` of each role, left to right.
    pub fn from_fn(f: impl FnMut(Role) -> T) -> Self {
        PerRole(Role::ALL.map(f))
    }

    /// Each role with its value, left to right.
    pub fn iter(&self) -> impl Iterator<Item = (Role, &T)> {
        Role::ALL.into_iter().zip(&self.0)
    }

    /// Each role with its value, mutably.
    pub fn iter_mut(&mut self) -> impl Iterator<Item = (Role, &mut T)> {
        Role::ALL.into_iter().zip(&mut self.0)
    }
}

impl<T> From<[T; 3]> for PerRole<T> {
    /// The values of the views left to right (pose, shape, result).
    fn from(values: [T; 3]) -> Self {
        PerRole(values)
    }
}

impl<T> std::ops::Index<Role> for PerRole<T> {
    type Output = T;
    fn index(&self, role: Role) -> &T {
        &self.0[role as usize]
    }
}

impl<T> std::ops::IndexMut<Role> for PerRole<T> {
    fn index_mut(&mut self, role: Role) -> &mut T {
        &mut self.0[role as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn per_role_slots_follow_the_views_left_to_right() {
        let slots = PerRole::from_fn(|role| Role::ALL.iter().position(|r| *r == role));
        for (role, slot) in slots.iter() {
            assert_eq!(*slot, Some(role as usize));
            assert_eq!(slots[role], Some(role as usize));
        }
    }
}
