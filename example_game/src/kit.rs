//! Building the level's meshes: boxes, quads and pyramids merged into one
//! [`Mesh`] per material, so a whole level is a handful of draws.

use glam::{Vec2, Vec3};
use lantern::Mesh;

/// A mesh under construction.
#[derive(Clone, Debug, Default)]
pub struct Kit(pub Mesh);

impl Kit {
    /// Whether nothing was added.
    pub fn is_empty(&self) -> bool {
        self.0.indices.is_empty()
    }

    /// A flat quad; the corners go round its edge in either order, `normal` says which side is the front.
    pub fn quad(&mut self, corners: [Vec3; 4], normal: Vec3) {
        let m = &mut self.0;
        let base = m.positions.len() as u32;
        for (i, c) in corners.iter().enumerate() {
            m.positions.push(*c);
            m.normals.push(normal);
            m.uvs
                .push(Vec2::new((i == 1 || i == 2) as u32 as f32, (i >= 2) as u32 as f32));
        }
        let facing = (corners[1] - corners[0]).cross(corners[2] - corners[0]).dot(normal) >= 0.0;
        let order = if facing { [0, 1, 2, 0, 2, 3] } else { [0, 2, 1, 0, 3, 2] };
        m.indices.extend(order.iter().map(|&i| base + i));
    }

    /// A triangle facing away from `inside`.
    pub fn triangle(&mut self, a: Vec3, b: Vec3, c: Vec3, inside: Vec3) {
        let m = &mut self.0;
        let mut n = (b - a).cross(c - a).normalize_or_zero();
        let base = m.positions.len() as u32;
        let (b, c) = if n.dot(a - inside) < 0.0 {
            n = -n;
            (c, b)
        } else {
            (b, c)
        };
        for p in [a, b, c] {
            m.positions.push(p);
            m.normals.push(n);
            m.uvs.push(Vec2::ZERO);
        }
        m.indices.extend([base, base + 1, base + 2]);
    }

    /// An axis-aligned box from `min` to `max`, flat faces.
    pub fn cuboid(&mut self, min: Vec3, max: Vec3) {
        let c = (min + max) * 0.5;
        let h = (max - min) * 0.5;
        for (n, u, v) in [
            (Vec3::X, Vec3::Y, Vec3::Z),
            (Vec3::NEG_X, Vec3::Y, Vec3::Z),
            (Vec3::Y, Vec3::X, Vec3::Z),
            (Vec3::NEG_Y, Vec3::X, Vec3::Z),
            (Vec3::Z, Vec3::X, Vec3::Y),
            (Vec3::NEG_Z, Vec3::X, Vec3::Y),
        ] {
            let (n, u, v) = (n * h, u * h, v * h);
            self.quad(
                [c + n - u - v, c + n + u - v, c + n + u + v, c + n - u + v],
                n.normalize(),
            );
        }
    }

    /// An upward-facing square of half-size `half` centred at `center`.
    pub fn top(&mut self, center: Vec3, half: f32) {
        let (x, z) = (Vec3::X * half, Vec3::Z * half);
        self.quad(
            [center - x - z, center + x - z, center + x + z, center - x + z],
            Vec3::Y,
        );
    }

    /// A four-sided pyramid on a square base of half-size `half` at `base`, apex `height` above.
    pub fn pyramid(&mut self, base: Vec3, half: f32, height: f32) {
        let apex = base + Vec3::Y * height;
        let inside = base + Vec3::Y * (height * 0.25);
        let c = [
            base + Vec3::new(-half, 0.0, -half),
            base + Vec3::new(half, 0.0, -half),
            base + Vec3::new(half, 0.0, half),
            base + Vec3::new(-half, 0.0, half),
        ];
        for i in 0..4 {
            self.triangle(c[i], c[(i + 1) % 4], apex, inside);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every triangle winds counter-clockwise seen from its normal's side.
    fn assert_front_faces(k: &Kit) {
        let m = &k.0;
        for t in m.indices.chunks(3) {
            let [a, b, c] = [0, 1, 2].map(|i| m.positions[t[i] as usize]);
            let face = (b - a).cross(c - a);
            assert!(face.dot(m.normals[t[0] as usize]) > 0.0);
        }
    }

    #[test]
    fn shapes_face_outwards() {
        let mut k = Kit::default();
        k.cuboid(Vec3::new(-1.0, -2.0, -0.5), Vec3::new(1.0, 0.0, 0.5));
        k.top(Vec3::new(0.0, 1.0, 0.0), 0.5);
        k.pyramid(Vec3::ZERO, 0.2, 0.5);
        assert_front_faces(&k);
        assert_eq!(k.0.indices.len(), 6 * 6 + 6 + 4 * 3);
        // The box's normals point away from its centre.
        for (p, n) in k.0.positions.iter().zip(&k.0.normals).take(24) {
            assert!((*p - Vec3::new(0.0, -1.0, 0.0)).dot(*n) > 0.0);
        }
    }
}
