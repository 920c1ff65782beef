//! The drum: a closed polygonal prism of triangular facets (section 2.3), in its
//! own co-rotating frame (axis z through the origin).
//!
//! The triangulation is that of YADE's `geom.facetCylinder(segmentsNumber = n,
//! wallMask = 7)` and of `benches/peers/liggghts/make_drum_stl.py`: per sector k, one
//! fan triangle on each end cap and two on the side, facet index `4 k + t`.

use crate::model::Vec3;
use std::f64::consts::PI;

/// Which feature of a triangle holds the closest point to a sphere centre.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Feature {
    Face,
    Edge,
    Vertex,
}

#[derive(Debug, Clone)]
pub struct Facet {
    pub a: Vec3,
    pub b: Vec3,
    pub c: Vec3,
    /// Unit normal pointing into the drum.
    pub normal: Vec3,
}

/// A sphere-facet contact in the drum frame.
#[derive(Debug, Clone, Copy)]
pub struct FacetHit {
    pub facet: u32,
    /// Overlap r - distance [m] (> 0).
    pub overlap: f64,
    /// Unit normal from the contact point towards the sphere centre.
    pub normal: Vec3,
    /// Contact point on the facet.
    pub point: Vec3,
    pub feature: Feature,
}

#[derive(Debug, Clone)]
pub struct DrumMesh {
    pub radius: f64,
    pub length: f64,
    pub sides: u32,
    pub facets: Vec<Facet>,
    /// Radius of the circle inscribed in the polygon, R cos(pi / n).
    pub inscribed_radius: f64,
}

impl DrumMesh {
    pub fn new(radius: f64, length: f64, sides: u32) -> Self {
        let n = sides as usize;
        let h = 0.5 * length;
        let ring = |k: usize, z: f64| {
            let a = 2.0 * PI * k as f64 / n as f64;
            Vec3::new(radius * a.cos(), radius * a.sin(), z)
        };
        let top0 = Vec3::new(0.0, 0.0, h);
        let bot0 = Vec3::new(0.0, 0.0, -h);
        let mut facets = Vec::with_capacity(4 * n);
        for k in 0..n {
            let (t1, t2) = (ring(k, h), ring(k + 1, h));
            let (b1, b2) = (ring(k, -h), ring(k + 1, -h));
            for (a, b, c) in [(top0, t2, t1), (bot0, b1, b2), (t2, b2, b1), (b1, t1, t2)] {
                let mut normal = (b - a).cross(&(c - a)).normalize();
                let centroid = (a + b + c) / 3.0;
                // Inward: towards the axis for the side, towards z = 0 for the caps.
                let inward = if is_cap(a, b, c) {
                    Vec3::new(0.0, 0.0, -centroid.z)
                } else {
                    Vec3::new(-centroid.x, -centroid.y, 0.0)
                };
                if normal.dot(&inward) < 0.0 {
                    normal = -normal;
                }
                facets.push(Facet { a, b, c, normal });
            }
        }
        DrumMesh {
            radius,
            length,
            sides,
            facets,
            inscribed_radius: radius * (PI / n as f64).cos(),
        }
    }

    /// Contacts of a sphere (centre `p` in the drum frame, radius `r`) with the
    /// facets, sorted by facet index. Face contacts are kept (a coplanar duplicate
    /// across a triangle diagonal only once); an edge or vertex contact is kept only
    /// when the sphere has no face contact, and a point shared by several facets
    /// counts once. In a convex container the closest boundary point of an inner
    /// sphere is always on a face, so edges and vertices never double-count.
    /// Returns the number of hits written into `out` (at most its length).
    pub fn contacts(&self, p: Vec3, r: f64, out: &mut [FacetHit]) -> usize {
        let near = self.near(p, r);
        if !near.any() {
            return 0;
        }
        let mut hits: [Option<FacetHit>; MAX_WALL_HITS] = [None; MAX_WALL_HITS];
        let mut count = 0;
        self.for_each_window_facet(p, r, near, |id| {
            if count < MAX_WALL_HITS {
                if let Some(hit) = sphere_triangle(&self.facets[id as usize], id, p, r) {
                    hits[count] = Some(hit);
                    count += 1;
                }
            }
        });
        resolve_hits(&mut hits[..count], r, out)
    }

    /// [`Self::contacts`] with the facets to test given: `candidates`, in
    /// ascending id, must hold every facet the sphere touches (as
    /// [`Self::candidates`] lists them for a nearby position), and at most
    /// [`MAX_WALL_HITS`] of them. The result is then that of `contacts`, bit
    /// for bit: `sphere_triangle` alone decides each contact in both (here
    /// on every candidate, there on every facet of the sectors and kinds
    /// the window and `near` leave, which never leave out a touching one),
    /// and neither truncates.
    /// No kind filter here: for the few candidates of a particle, the
    /// triangle test is cheaper than the filter's square root.
    pub fn contacts_among(
        &self,
        p: Vec3,
        r: f64,
        candidates: &[u16],
        out: &mut [FacetHit],
    ) -> usize {
        if candidates.is_empty() {
            return 0;
        }
        debug_assert!(candidates.len() <= MAX_WALL_HITS);
        let mut hits: [Option<FacetHit>; MAX_WALL_HITS] = [None; MAX_WALL_HITS];
        let mut count = 0;
        for &id in candidates {
            let id = u32::from(id);
            if let Some(hit) = sphere_triangle(&self.facets[id as usize], id, p, r) {
                hits[count] = Some(hit);
                count += 1;
            }
        }
        resolve_hits(&mut hits[..count], r, out)
    }

    /// The facets within `reach` of `p` (any feature), in ascending id, into
    /// `out`; `None` when there are more than `out.len()`. A sphere of radius
    /// r at any point within `reach - r` of `p` can touch only these.
    pub fn candidates(&self, p: Vec3, reach: f64, out: &mut [u16]) -> Option<usize> {
        let near = self.near(p, reach);
        let mut count = 0;
        let mut overflow = false;
        if near.any() {
            self.for_each_window_facet(p, reach, near, |id| {
                if facet_within(&self.facets[id as usize], p, reach) {
                    if count < out.len() {
                        out[count] = id as u16;
                        count += 1;
                    } else {
                        overflow = true;
                    }
                }
            });
        }
        if overflow {
            return None;
        }
        out[..count].sort_unstable();
        Some(count)
    }

    /// Which kinds of facet a sphere at `p` of radius `r` can reach: a
    /// filter that only prunes, widened by [`NEAR_SLACK`] so that it never
    /// prunes a facet that `sphere_triangle`, which decides every contact,
    /// finds touching (where the two tests, rounded differently, would
    /// disagree within rounding of zero gap).
    fn near(&self, p: Vec3, r: f64) -> Near {
        let rho = (p.x * p.x + p.y * p.y).sqrt();
        let slack = NEAR_SLACK * (self.radius + self.length);
        Near {
            rho,
            side: rho > self.inscribed_radius - r - slack,
            top: p.z > 0.5 * self.length - r - slack,
            bottom: p.z < -0.5 * self.length + r + slack,
        }
    }

    /// Calls `visit` with every facet of the kinds `near` allows in the
    /// sectors the sphere can reach, sector by sector from the window's start.
    fn for_each_window_facet(&self, p: Vec3, r: f64, near: Near, mut visit: impl FnMut(u32)) {
        let n = self.sides as i64;
        let w = 2.0 * PI / n as f64;
        let rho = near.rho;
        // Candidate sectors: those within the angular half-width asin(r / rho)
        // of the sphere as seen from the axis. Both angles are bounded from
        // above cheaply (only the candidate set widens, never the contacts).
        let ratio = r / rho;
        let (k_lo, k_hi) = if rho <= r || ratio > 0.7 {
            (0, n - 1)
        } else {
            let phi = approximate_angle(p.x, p.y);
            // asin(x) <= x / sqrt(1 - x^2) = tan(asin(x)).
            let half = ratio / (1.0 - ratio * ratio).sqrt() + ANGLE_SLACK;
            let lo = ((phi - half) / w).floor() as i64;
            let hi = ((phi + half) / w).floor() as i64;
            if hi - lo + 1 >= n {
                (0, n - 1)
            } else {
                (lo, hi)
            }
        };
        for k in k_lo..=k_hi {
            let sector = k.rem_euclid(n) as u32;
            for t in 0..4 {
                let id = 4 * sector + t;
                if near.allows(id) {
                    visit(id);
                }
            }
        }
    }
}

/// Which facet kinds a sphere can reach (facet 4 k + t: t = 0 top cap,
/// 1 bottom cap, 2 and 3 side).
#[derive(Debug, Clone, Copy)]
struct Near {
    rho: f64,
    side: bool,
    top: bool,
    bottom: bool,
}

impl Near {
    fn any(&self) -> bool {
        self.side || self.top || self.bottom
    }

    fn allows(&self, id: u32) -> bool {
        match id % 4 {
            0 => self.top,
            1 => self.bottom,
            _ => self.side,
        }
    }
}

/// The raw hits sorted by facet, faces preferred over edges and vertices,
/// one hit per shared point, into `out`; returns how many.
fn resolve_hits(hits: &mut [Option<FacetHit>], r: f64, out: &mut [FacetHit]) -> usize {
    // Sort by facet index (insertion sort; a handful of entries).
    for i in 1..hits.len() {
        let mut j = i;
        while j > 0 && hits[j - 1].unwrap().facet > hits[j].unwrap().facet {
            hits.swap(j - 1, j);
            j -= 1;
        }
    }
    let has_face = hits.iter().any(|h| h.unwrap().feature == Feature::Face);
    let mut kept = 0;
    for h in hits.iter().map(|h| h.unwrap()) {
        let duplicate = out[..kept].iter().any(|o| {
            if h.feature == Feature::Face {
                o.feature == Feature::Face && (o.normal - h.normal).norm_squared() < 1e-20
            } else {
                (o.point - h.point).norm_squared() <= 1e-24 * r * r
            }
        });
        let wanted = h.feature == Feature::Face || !has_face;
        if wanted && !duplicate && kept < out.len() {
            out[kept] = h;
            kept += 1;
        }
    }
    kept
}

/// Whether any point of the triangle lies within `reach` of `p` (a
/// conservative candidate test: a centre exactly on the triangle counts).
fn facet_within(f: &Facet, p: Vec3, reach: f64) -> bool {
    let dist_plane = (p - f.a).dot(&f.normal);
    if dist_plane >= reach || dist_plane <= -reach {
        return false;
    }
    let (q, _) = closest_point_on_triangle(p, f.a, f.b, f.c);
    (p - q).norm_squared() < reach * reach
}

/// Bound on the error of [`approximate_angle`] [rad], with a margin.
const ANGLE_SLACK: f64 = 0.01;

/// The polar angle of (x, y) in [0, 2 pi), within 0.0039 rad: atan(t) ~
/// pi/4 t + 0.273 t (1 - |t|) on |t| <= 1 (Rajan et al., IEEE Signal
/// Processing Magazine 23, 2006), unfolded by octant. Cheaper than `atan2`,
/// and only used to choose candidate facets.
fn approximate_angle(x: f64, y: f64) -> f64 {
    let (ax, ay) = (x.abs(), y.abs());
    let atan_unit = |t: f64| t * (0.25 * PI + 0.273 * (1.0 - t));
    // Angle in the first quadrant.
    let q = if ay <= ax {
        atan_unit(ay / ax)
    } else {
        0.5 * PI - atan_unit(ax / ay)
    };
    match (x >= 0.0, y >= 0.0) {
        (true, true) => q,
        (false, true) => PI - q,
        (false, false) => PI + q,
        (true, false) => 2.0 * PI - q,
    }
}

/// Relative widening of [`DrumMesh::near`]'s filter, against the drum's
/// size: far above the rounding of its tests and of `sphere_triangle`'s
/// (about 1e-16 of the size), far below any gap that matters.
const NEAR_SLACK: f64 = 1e-9;

/// At most this many wall contacts per particle and step.
pub const MAX_WALL_HITS: usize = 8;

fn is_cap(a: Vec3, b: Vec3, c: Vec3) -> bool {
    a.z == b.z && b.z == c.z
}

/// Contact of a sphere with one triangle, or `None`.
fn sphere_triangle(f: &Facet, id: u32, p: Vec3, r: f64) -> Option<FacetHit> {
    let dist_plane = (p - f.a).dot(&f.normal);
    // (Written so that a NaN distance, from a blown-up position, is no
    // contact either, as `near` finds for it in the full search.)
    if !(dist_plane < r && dist_plane > -r) {
        return None;
    }
    let (q, feature) = closest_point_on_triangle(p, f.a, f.b, f.c);
    if feature == Feature::Face {
        return Some(FacetHit {
            facet: id,
            overlap: r - dist_plane,
            normal: f.normal,
            point: q,
            feature,
        });
    }
    let d = p - q;
    let dist = d.norm();
    if dist >= r || dist == 0.0 {
        return None;
    }
    Some(FacetHit {
        facet: id,
        overlap: r - dist,
        normal: d / dist,
        point: q,
        feature,
    })
}

/// Closest point on triangle abc to p (Ericson, Real-Time Collision Detection, 5.1.5).
pub fn closest_point_on_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> (Vec3, Feature) {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(&ap);
    let d2 = ac.dot(&ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Feature::Vertex);
    }
    let bp = p - b;
    let d3 = ab.dot(&bp);
    let d4 = ac.dot(&bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Feature::Vertex);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + ab * v, Feature::Edge);
    }
    let cp = p - c;
    let d5 = ab.dot(&cp);
    let d6 = ac.dot(&cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (c, Feature::Vertex);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + ac * w, Feature::Edge);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, Feature::Edge);
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    (a + ab * v + ac * w, Feature::Face)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every facet tested, then `contacts`' selection: the reference for its
    /// candidate sectors.
    fn contacts_general(m: &DrumMesh, p: Vec3, r: f64, out: &mut [FacetHit]) -> usize {
        let mut hits = [EMPTY; MAX_WALL_HITS];
        let mut count = 0;
        for id in 0..m.facets.len() as u32 {
            if let Some(h) = sphere_triangle(&m.facets[id as usize], id, p, r) {
                if count < MAX_WALL_HITS {
                    hits[count] = h;
                    count += 1;
                }
            }
        }
        let has_face = hits[..count].iter().any(|h| h.feature == Feature::Face);
        let mut kept = 0;
        for h in &hits[..count] {
            let duplicate = out[..kept].iter().any(|o| {
                if h.feature == Feature::Face {
                    o.feature == Feature::Face && (o.normal - h.normal).norm_squared() < 1e-20
                } else {
                    (o.point - h.point).norm_squared() <= 1e-24 * r * r
                }
            });
            if (h.feature == Feature::Face || !has_face) && !duplicate && kept < out.len() {
                out[kept] = *h;
                kept += 1;
            }
        }
        kept
    }

    const EMPTY: FacetHit = FacetHit {
        facet: 0,
        overlap: 0.0,
        normal: Vec3::new(0.0, 0.0, 0.0),
        point: Vec3::new(0.0, 0.0, 0.0),
        feature: Feature::Face,
    };

    #[test]
    fn candidate_sectors_find_every_contact() {
        let m = DrumMesh::new(0.022, 0.036, 48);
        use crate::model::rng::{CounterRng, Stream};
        let mut rng = CounterRng::new(7, Stream::Fill);
        let mut unit = || rng.unit();
        let mut with_contact = 0;
        for _ in 0..200_000 {
            let r = 0.0005 + 0.002 * unit();
            let rho = m.radius * (0.8 + 0.25 * unit());
            let a = 2.0 * PI * unit();
            let z = (unit() - 0.5) * (m.length + 0.004);
            let p = Vec3::new(rho * a.cos(), rho * a.sin(), z);
            let (mut a_out, mut b_out) = ([EMPTY; 4], [EMPTY; 4]);
            let na = m.contacts(p, r, &mut a_out);
            let nb = contacts_general(&m, p, r, &mut b_out);
            assert_eq!(na, nb, "at {p:?}, r {r}");
            for (x, y) in a_out[..na].iter().zip(&b_out[..nb]) {
                assert_eq!((x.facet, x.feature), (y.facet, y.feature));
                assert_eq!(x.overlap.to_bits(), y.overlap.to_bits());
                assert_eq!(x.normal, y.normal);
            }
            with_contact += usize::from(na > 0);
        }
        assert!(with_contact > 10_000, "{with_contact}");
    }

    /// `near` only prunes: `contacts` finds what testing every facet finds,
    /// also for spheres whose gap to a side or cap facet is within a few
    /// rounding steps of zero, where the filter's tests and the triangle
    /// test, rounded differently, could disagree without its slack.
    #[test]
    fn contacts_are_those_of_every_facet_even_at_zero_gap() {
        let m = DrumMesh::new(0.022, 0.036, 48);
        use crate::model::rng::{CounterRng, Stream};
        let mut rng = CounterRng::new(5, Stream::Fill);
        let mut unit = || rng.unit();
        let mut borderline_hits = 0;
        for k in 0..100_000 {
            let a = 2.0 * PI * unit();
            let rho = m.radius * (0.8 + 0.2 * unit());
            let z = (unit() - 0.5) * m.length;
            let p = Vec3::new(rho * a.cos(), rho * a.sin(), z);
            // r at the gap to one facet (a side or a cap), a few ulps either way.
            let f = &m.facets[(unit() * m.facets.len() as f64) as usize % m.facets.len()];
            let dist = (p - f.a).dot(&f.normal).abs();
            let ulps = (k % 7) as i64 - 3;
            let r = f64::from_bits((dist.to_bits() as i64 + ulps) as u64);
            // (Spheres of the drum's sizes, touching a few facets.)
            if !(1e-4..3e-3).contains(&r) {
                continue;
            }
            let mut all: [Option<FacetHit>; MAX_WALL_HITS] = [None; MAX_WALL_HITS];
            let mut count = 0;
            for (id, f) in m.facets.iter().enumerate() {
                if let Some(hit) = sphere_triangle(f, id as u32, p, r) {
                    if count < MAX_WALL_HITS {
                        all[count] = Some(hit);
                        count += 1;
                    }
                }
            }
            let (mut want, mut got) = ([EMPTY; 4], [EMPTY; 4]);
            let nw = resolve_hits(&mut all[..count], r, &mut want);
            let ng = m.contacts(p, r, &mut got);
            assert_eq!(ng, nw, "at {p:?}, r {r}");
            for (x, y) in got[..ng].iter().zip(&want[..nw]) {
                assert_eq!(
                    (x.facet, x.overlap.to_bits()),
                    (y.facet, y.overlap.to_bits())
                );
            }
            borderline_hits += usize::from(nw > 0 && ulps > 0);
        }
        assert!(borderline_hits > 1000, "{borderline_hits}");
        // A blown-up (NaN) position touches nothing in either search.
        let (nan, mut out) = (Vec3::new(f64::NAN, 0.01, 0.0), [EMPTY; 4]);
        assert_eq!(m.contacts(nan, 1e-3, &mut out), 0);
        assert_eq!(m.contacts_among(nan, 1e-3, &[2, 3, 6, 7], &mut out), 0);
    }

    /// Candidates listed at a position p0 with the reach r + m hold every
    /// facet a sphere of radius r touches anywhere within m of p0, so that
    /// `contacts_among` gives `contacts`' hits bit for bit (or the list
    /// overflows and the caller searches). Points all over the drum,
    /// including the axis at the caps where every fan triangle is in reach.
    #[test]
    fn listed_candidates_give_the_contacts_bit_for_bit() {
        let m = DrumMesh::new(0.022, 0.036, 48);
        use crate::model::rng::{CounterRng, Stream};
        let mut rng = CounterRng::new(11, Stream::Fill);
        let mut unit = || rng.unit();
        let (mut with_contact, mut searched) = (0, 0);
        for k in 0..200_000 {
            let r = 0.0005 + 0.002 * unit();
            let margin = 0.0004 * unit();
            let rho = m.radius
                * if k % 10 == 0 {
                    0.1 * unit()
                } else {
                    0.8 + 0.25 * unit()
                };
            let a = 2.0 * PI * unit();
            let z = (unit() - 0.5) * (m.length + 0.004);
            let p0 = Vec3::new(rho * a.cos(), rho * a.sin(), z);
            let mut ids = [0u16; MAX_WALL_HITS];
            let Some(n) = m.candidates(p0, r + margin, &mut ids) else {
                searched += 1;
                continue;
            };
            assert!(ids[..n].windows(2).all(|w| w[0] < w[1]));
            // A point within the margin of p0 (a random direction, length < margin).
            let d = Vec3::new(unit() - 0.5, unit() - 0.5, unit() - 0.5);
            let p = p0 + d * (margin * unit() / (d.norm() + 1e-300)).min(margin);
            let (mut a_out, mut b_out) = ([EMPTY; 4], [EMPTY; 4]);
            let na = m.contacts(p, r, &mut a_out);
            let nb = m.contacts_among(p, r, &ids[..n], &mut b_out);
            assert_eq!(na, nb, "at {p:?}, r {r}, from {p0:?}");
            for (x, y) in a_out[..na].iter().zip(&b_out[..nb]) {
                assert_eq!((x.facet, x.feature), (y.facet, y.feature));
                assert_eq!(x.overlap.to_bits(), y.overlap.to_bits());
                assert_eq!(x.normal, y.normal);
                assert_eq!(x.point, y.point);
            }
            with_contact += usize::from(na > 0);
        }
        assert!(with_contact > 10_000, "{with_contact}");
        assert!(searched > 0 && searched < 20_000, "{searched}");
    }

    #[test]
    fn approximate_angle_is_within_its_slack() {
        let mut worst: f64 = 0.0;
        for k in 0..100_000 {
            let a = 2.0 * PI * (k as f64 + 0.5) / 100_000.0;
            let exact = a.sin().atan2(a.cos()).rem_euclid(2.0 * PI);
            let mut d = (approximate_angle(a.cos(), a.sin()) - exact).abs();
            d = d.min(2.0 * PI - d);
            worst = worst.max(d);
        }
        assert!(worst < 0.0039, "worst error {worst}");
        assert!(worst < ANGLE_SLACK);
        assert_eq!(approximate_angle(1.0, 0.0), 0.0);
        assert!((approximate_angle(0.0, 1.0) - 0.5 * PI).abs() < 1e-15);
    }

    #[test]
    fn mesh_has_four_triangles_per_side_with_inward_normals() {
        let m = DrumMesh::new(0.022, 0.036, 48);
        assert_eq!(m.facets.len(), 192);
        for f in &m.facets {
            let centroid = (f.a + f.b + f.c) / 3.0;
            assert!(f.normal.dot(&(-centroid)) > 0.0);
        }
    }

    #[test]
    fn sphere_on_the_side_touches_one_face_even_on_the_diagonal() {
        let m = DrumMesh::new(0.022, 0.036, 48);
        let mut out = [FacetHit {
            facet: 0,
            overlap: 0.0,
            normal: Vec3::zeros(),
            point: Vec3::zeros(),
            feature: Feature::Face,
        }; MAX_WALL_HITS];
        // Centre of sector 0's side rectangle lies on its diagonal.
        let w = 2.0 * PI / 48.0;
        let mid = Vec3::new((0.5 * w).cos(), (0.5 * w).sin(), 0.0) * (m.inscribed_radius - 0.0009);
        let n = m.contacts(mid, 0.001, &mut out);
        assert_eq!(n, 1);
        assert!((out[0].overlap - 0.0001).abs() < 1e-12);
        // Touching the cap and the side at once: two faces.
        let corner = Vec3::new(m.inscribed_radius - 0.0009, 0.0, 0.018 - 0.0009);
        let corner = nalgebra::Rotation3::from_axis_angle(&Vec3::z_axis(), 0.3 * w) * corner;
        let n = m.contacts(corner, 0.001, &mut out);
        assert_eq!(n, 2);
    }
}
