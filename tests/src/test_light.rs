//! A point or spot light as the cluster tests describe it, independently of
//! Lantern's components: where it is, how far it reaches and, for a spot, its
//! cone. The tests compare Lantern's lists against [`TestLight::influences`].

use glam::Vec3;
use lantern::cluster::LightBound;

/// A light in view space.
#[derive(Clone, Copy, Debug)]
pub struct TestLight {
    /// Position.
    pub position: Vec3,
    /// Range (or cull radius).
    pub reach: f32,
    /// For a spot: unit axis and outer angle.
    pub spot: Option<(Vec3, f32)>,
}

impl TestLight {
    /// Lantern's bound for it.
    pub fn bound(&self) -> LightBound {
        match self.spot {
            None => LightBound::point(self.position, self.reach),
            Some((axis, outer)) => LightBound::spot(self.position, axis, self.reach, outer),
        }
    }

    /// The true influence volume: inside the sphere, and for spots inside the cone.
    pub fn influences(&self, p: Vec3) -> bool {
        let d = p - self.position;
        if d.length() > self.reach {
            return false;
        }
        match self.spot {
            None => true,
            Some((axis, outer)) => d.length() < 1e-9 || d.normalize().dot(axis) >= outer.cos(),
        }
    }
}
