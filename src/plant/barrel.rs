//! A smooth barrel: the roller shape of the Rapier plant's `rollers` wheels.
//!
//! A roller turns about its own axis (local x), so its shape must be a solid of revolution about
//! that axis; and the wheel's envelope must stay a circle of radius r about the hub, so at distance
//! s along the axis its radius is ρ(s) = √(r² − s²) − R_c, R_c being the axis's distance from the hub
//! centre. Convex hulls of sampled points are faceted both ways, and the facets around the axis
//! jam a strafing robot (to roll an n-gon under a load N takes about N·tan(π/n) sideways: 30 N for
//! 12 facets and 114 N of wheel load, more than a 24 V robot gives). So the barrel is given to
//! parry by its exact support function instead, and contacts are generated from that.

use rapier3d::parry::bounding_volume::{Aabb, BoundingSphere};
use rapier3d::parry::mass_properties::MassProperties;
use rapier3d::parry::math::{Real, Vector};
use rapier3d::parry::query::details::local_ray_intersection_with_support_map_with_params;
use rapier3d::parry::query::gjk::VoronoiSimplex;
use rapier3d::parry::query::point::local_point_projection_on_support_map;
use rapier3d::parry::query::{PointProjection, PointQuery, Ray, RayCast, RayIntersection};
use rapier3d::parry::shape::{
    FeatureId, PackedFeatureId, PolygonalFeature, PolygonalFeatureMap, Shape, ShapeType,
    SupportMap, TypedShape,
};

/// A barrel-shaped roller in its own frame: axis along x, centred at the origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Barrel {
    /// The wheel's envelope radius r (m).
    pub envelope_radius: Real,
    /// The distance R_c of the roller's axis from the hub centre (m).
    pub axis_offset: Real,
    /// Half the roller's length along its axis (m).
    pub half_length: Real,
}

impl Barrel {
    /// ρ(s): the barrel's radius at distance `s` along its axis.
    pub fn radius_at(&self, s: Real) -> Real {
        (self.envelope_radius * self.envelope_radius - s * s)
            .max(0.0)
            .sqrt()
            - self.axis_offset
    }

    /// The largest radius, at the middle.
    pub fn mid_radius(&self) -> Real {
        self.envelope_radius - self.axis_offset
    }
}

impl SupportMap for Barrel {
    /// argmax p·d over the barrel: the profile is concave, so for d = (d_x, d_⊥) the best axial
    /// position solves ρ'(s) = −d_x/|d_⊥|, i.e. s = r·d_x/|d|, clamped to the barrel's length.
    fn local_support_point(&self, dir: Vector) -> Vector {
        let perp = (dir.y * dir.y + dir.z * dir.z).sqrt();
        let len = (dir.x * dir.x + perp * perp).sqrt();
        let s = if len > 0.0 {
            (self.envelope_radius * dir.x / len).clamp(-self.half_length, self.half_length)
        } else {
            0.0
        };
        let rho = self.radius_at(s);
        if perp > 1e-12 {
            Vector::new(s, rho * dir.y / perp, rho * dir.z / perp)
        } else {
            Vector::new(s, rho, 0.0)
        }
    }
}

impl PolygonalFeatureMap for Barrel {
    /// A smooth surface: the support feature is the single support point.
    fn local_support_feature(&self, dir: Vector, out: &mut PolygonalFeature) {
        *out = PolygonalFeature::default();
        out.vertices[0] = self.local_support_point(dir);
        out.vids[0] = PackedFeatureId::vertex(0);
        out.fid = PackedFeatureId::vertex(0);
        out.num_vertices = 1;
    }
}

impl RayCast for Barrel {
    fn cast_local_ray_and_get_normal(
        &self,
        ray: &Ray,
        max_time_of_impact: Real,
        solid: bool,
    ) -> Option<RayIntersection> {
        local_ray_intersection_with_support_map_with_params(
            self,
            &mut VoronoiSimplex::new(),
            ray,
            max_time_of_impact,
            solid,
        )
    }
}

impl PointQuery for Barrel {
    fn project_local_point(&self, pt: Vector, solid: bool) -> PointProjection {
        local_point_projection_on_support_map(self, &mut VoronoiSimplex::new(), pt, solid)
    }

    fn project_local_point_and_get_feature(&self, pt: Vector) -> (PointProjection, FeatureId) {
        (self.project_local_point(pt, false), FeatureId::Unknown)
    }
}

impl Shape for Barrel {
    fn clone_dyn(&self) -> Box<dyn Shape> {
        Box::new(*self)
    }

    fn scale_dyn(&self, _scale: Vector, _num_subdivisions: u32) -> Option<Box<dyn Shape>> {
        None
    }

    fn compute_local_aabb(&self) -> Aabb {
        let rho = self.mid_radius();
        Aabb::new(
            Vector::new(-self.half_length, -rho, -rho),
            Vector::new(self.half_length, rho, rho),
        )
    }

    fn compute_local_bounding_sphere(&self) -> BoundingSphere {
        let rho = self.mid_radius();
        BoundingSphere::new(
            Vector::ZERO,
            (rho * rho + self.half_length * self.half_length).sqrt(),
        )
    }

    /// As a cylinder of the middle radius (the plant sets the rollers' mass explicitly).
    fn mass_properties(&self, density: Real) -> MassProperties {
        let rho = self.mid_radius();
        let m = density * std::f32::consts::PI * rho * rho * 2.0 * self.half_length;
        let axial = 0.5 * m * rho * rho;
        let across = m * (3.0 * rho * rho + 4.0 * self.half_length * self.half_length) / 12.0;
        MassProperties::new(Vector::ZERO, m, Vector::new(axial, across, across))
    }

    fn is_convex(&self) -> bool {
        true
    }

    fn shape_type(&self) -> ShapeType {
        ShapeType::Custom
    }

    fn as_typed_shape(&self) -> TypedShape<'_> {
        TypedShape::Custom(self)
    }

    fn ccd_thickness(&self) -> Real {
        self.radius_at(self.half_length)
    }

    fn ccd_angular_thickness(&self) -> Real {
        std::f32::consts::FRAC_PI_4
    }

    fn as_support_map(&self) -> Option<&dyn SupportMap> {
        Some(self as &dyn SupportMap)
    }

    fn as_polygonal_feature_map(&self) -> Option<(&dyn PolygonalFeatureMap, Real)> {
        Some((self as &dyn PolygonalFeatureMap, 0.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn barrel() -> Barrel {
        Barrel {
            envelope_radius: 0.058,
            axis_offset: 0.035,
            half_length: 0.03,
        }
    }

    #[test]
    fn support_points_lie_on_the_wheel_envelope_and_maximise_the_direction() {
        let b = barrel();
        for k in 0..200 {
            let a = k as f32 * 0.37;
            let dir = Vector::new(a.cos() * 0.3, a.sin(), (a * 1.7).cos());
            let p = b.local_support_point(dir);
            // Every sampled surface point does no better along `dir`.
            for i in 0..=20 {
                let s = -b.half_length + 2.0 * b.half_length * i as f32 / 20.0;
                for j in 0..24 {
                    let psi = std::f32::consts::TAU * j as f32 / 24.0;
                    let rho = b.radius_at(s);
                    let q = Vector::new(s, rho * psi.cos(), rho * psi.sin());
                    assert!(
                        q.dot(dir) <= p.dot(dir) + 1e-6,
                        "{q:?} beats {p:?} along {dir:?}"
                    );
                }
            }
        }
        // The outermost profile is the circle of radius r about the hub centre (at −R_c along y).
        for i in 0..=10 {
            let s = -b.half_length + 2.0 * b.half_length * i as f32 / 10.0;
            let outer = Vector::new(s, b.radius_at(s) + b.axis_offset, 0.0);
            assert!((outer.length() - b.envelope_radius).abs() < 1e-6);
        }
    }
}
