//! Shading kernel throughput: `shade` evaluations per second for 1, 4, 8 and 32 lights,
//! each light type, Phong and Blinn, local and infinite viewer, with and without specular,
//! and directional lights with Blinn's half vector computed per point or once. Lights are
//! made ready once (`Lights::new`, as the renderer does; `Lights::general` for "as given").
//! `shade_four/…`: the same point lights four points at a time (`Lights::shade_four`), as
//! the renderer lights its hits; `shade_eight_total/…`: eight at a time, colours only, as it
//! lights them for PNG output.
//! Inputs are generated up front and black-boxed; one element is one surface point.
//!
//! `RAYLIT_BENCH_QUICK=1` shortens the measurement.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use glam::Vec3;
use raylit::shade::{Emitter, Light, LightModel, Lights, Material, SpecularModel, Viewer};

mod support;
use support::config;

/// Surface points per iteration.
const POINTS: usize = 4096;

/// A small deterministic generator, so every run shades the same points.
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((self.0 >> 40) as f32) / (1u64 << 24) as f32
    }
    fn vec(&mut self) -> Vec3 {
        Vec3::new(self.next(), self.next(), self.next()) * 2.0 - 1.0
    }
}

#[derive(Clone, Copy)]
enum Kind {
    Directional,
    Point,
    Spot,
}

/// Points in front of the camera (at the origin, looking down -z) with normals facing it.
fn points(rng: &mut Lcg) -> Vec<(Vec3, Vec3)> {
    (0..POINTS)
        .map(|_| {
            let p = rng.vec() + Vec3::new(0.0, 0.0, -4.0);
            let n = (rng.vec() * 0.5 + Vec3::Z).normalize();
            (p, n)
        })
        .collect()
}

fn lights(rng: &mut Lcg, kind: Kind, count: usize) -> Vec<Light<f32>> {
    (0..count)
        .map(|_| {
            let position = rng.vec() * 3.0 + Vec3::new(0.0, 2.0, 0.0);
            let emitter = match kind {
                Kind::Directional => Emitter::Directional {
                    to_light: (rng.vec() * 0.3 + Vec3::Z).normalize(),
                },
                Kind::Point => Emitter::Point { position },
                Kind::Spot => Emitter::Spot {
                    position,
                    axis: (Vec3::new(0.0, 0.0, -4.0) - position).normalize(),
                    cos_cutoff: 30f32.to_radians().cos(),
                    exponent: 8.0,
                },
            };
            Light {
                emitter,
                ambient: Vec3::splat(0.05),
                diffuse: Vec3::splat(0.7) + rng.vec() * 0.2,
                specular: Vec3::splat(0.8),
                attenuation: match kind {
                    Kind::Directional => [1.0, 0.0, 0.0],
                    _ => [1.0, 0.05, 0.01],
                },
            }
        })
        .collect()
}

fn material(specular: bool) -> Material<f32> {
    Material {
        emission: Vec3::ZERO,
        ambient: Vec3::new(0.5, 0.1, 0.1),
        diffuse: Vec3::new(0.8, 0.2, 0.2),
        alpha: 1.0,
        specular: if specular {
            Vec3::splat(0.9)
        } else {
            Vec3::ZERO
        },
        shininess: 40.0,
    }
}

struct Case {
    name: String,
    kind: Kind,
    lights: usize,
    model: SpecularModel,
    local: bool,
    specular: bool,
    /// `Lights::new` (specialised, as the renderer makes them), else `Lights::general`.
    specialised: bool,
}

fn case(name: &str, kind: Kind, lights: usize) -> Case {
    Case {
        name: name.into(),
        kind,
        lights,
        model: SpecularModel::Blinn,
        local: true,
        specular: true,
        specialised: true,
    }
}

fn cases() -> Vec<(&'static str, Vec<Case>)> {
    let mut by_count = Vec::new();
    for n in [1, 4, 8, 32] {
        by_count.push(case(&n.to_string(), Kind::Point, n));
    }
    let by_type = vec![
        case("directional", Kind::Directional, 4),
        case("point", Kind::Point, 4),
        case("spot", Kind::Spot, 4),
    ];
    let by_model = vec![
        Case {
            model: SpecularModel::Phong,
            ..case("phong", Kind::Point, 4)
        },
        case("blinn", Kind::Point, 4),
    ];
    let by_viewer = vec![
        case("local", Kind::Point, 4),
        Case {
            local: false,
            ..case("infinite", Kind::Point, 4)
        },
    ];
    let by_specular = vec![
        case("with", Kind::Point, 4),
        Case {
            specular: false,
            ..case("without", Kind::Point, 4)
        },
    ];
    let infinite = |name: &str, specialised| Case {
        local: false,
        specialised,
        ..case(name, Kind::Directional, 4)
    };
    let by_preparation = vec![infinite("general", false), infinite("specialised", true)];
    vec![
        ("shade/lights (point, blinn, local)", by_count),
        ("shade/light_type (4 lights)", by_type),
        ("shade/model (4 point lights)", by_model),
        ("shade/viewer (4 point lights)", by_viewer),
        ("shade/specular (4 point lights)", by_specular),
        (
            "shade/half vector (4 directional lights, infinite viewer)",
            by_preparation,
        ),
    ]
}

/// `n` point lights made ready under Blinn's model and a local viewer, and a specular
/// material: the cases of the `shade_four` and `shade_eight_total` groups.
fn point_lights(rng: &mut Lcg, n: usize) -> (Lights<f32>, Material<f32>, LightModel<f32>) {
    let model = LightModel {
        ambient: Vec3::splat(0.2),
        viewer: Viewer::Local(Vec3::ZERO),
        specular_model: SpecularModel::Blinn,
    };
    let lights = Lights::new(&lights(rng, Kind::Point, n), &model);
    (lights, material(true), model)
}

fn bench(c: &mut Criterion) {
    let mut rng = Lcg(0x5eed);
    let pts = points(&mut rng);
    for (group_name, group_cases) in cases() {
        let mut group = c.benchmark_group(group_name);
        group.throughput(Throughput::Elements(POINTS as u64));
        for cs in group_cases {
            let lights = lights(&mut rng, cs.kind, cs.lights);
            let material = material(cs.specular);
            let model = LightModel {
                ambient: Vec3::splat(0.2),
                viewer: if cs.local {
                    Viewer::Local(Vec3::ZERO)
                } else {
                    Viewer::Infinite(Vec3::Z)
                },
                specular_model: cs.model,
            };
            let lights = if cs.specialised {
                Lights::new(&lights, &model)
            } else {
                Lights::general(&lights, &model)
            };
            group.bench_function(&cs.name, |b| {
                b.iter(|| {
                    let mut sum = Vec3::ZERO;
                    for &(p, n) in black_box(&pts) {
                        let c = black_box(&lights).shade(
                            black_box(p),
                            black_box(n),
                            black_box(&material),
                            black_box(&model),
                        );
                        sum += c.total();
                    }
                    sum
                });
            });
        }
        group.finish();
    }
    // Four points at a time, as the renderer lights its hits.
    let mut group = c.benchmark_group("shade_four/lights (point, blinn, local)");
    group.throughput(Throughput::Elements(POINTS as u64));
    for n in [1, 4, 8, 32] {
        let (lights, material, model) = point_lights(&mut rng, n);
        group.bench_function(n.to_string(), |b| {
            b.iter(|| {
                let mut sum = Vec3::ZERO;
                for four in black_box(&pts).chunks_exact(4) {
                    let c = black_box(&lights).shade_four(
                        std::array::from_fn(|i| four[i].0),
                        std::array::from_fn(|i| four[i].1),
                        [black_box(&material); 4],
                        black_box(&model),
                    );
                    sum += c.iter().map(|c| c.total()).sum::<Vec3>();
                }
                sum
            });
        });
    }
    group.finish();
    // Eight points at a time, their colours only: how the renderer lights hits for PNG
    // output.
    let mut group = c.benchmark_group("shade_eight_total/lights (point, blinn, local)");
    group.throughput(Throughput::Elements(POINTS as u64));
    for n in [1, 4, 8, 32] {
        let (lights, material, model) = point_lights(&mut rng, n);
        group.bench_function(n.to_string(), |b| {
            b.iter(|| {
                let mut sum = 0.0;
                for eight in black_box(&pts).chunks_exact(8) {
                    let [r, g, b] = black_box(&lights).shade_eight_total(
                        std::array::from_fn(|i| eight[i].0),
                        std::array::from_fn(|i| eight[i].1),
                        [black_box(&material); 8],
                        black_box(&model),
                    );
                    sum += (r + g + b).reduce_add();
                }
                sum
            });
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = config();
    targets = bench
}
criterion_main!(benches);
