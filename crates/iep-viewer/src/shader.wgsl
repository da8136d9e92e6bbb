// Lit, depth-tested meshes with per-vertex colours, and their wireframe.

struct Uniforms {
    view_projection: mat4x4<f32>,
    eye: vec4<f32>,
    light: vec4<f32>,
    wire: vec4<f32>,
};

@group(0) @binding(0) var<uniform> u: Uniforms;

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) colour: vec3<f32>,
};

@vertex
fn vs_main(
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) colour: vec3<f32>,
) -> VertexOut {
    var out: VertexOut;
    out.clip = u.view_projection * vec4<f32>(position, 1.0);
    out.world = position;
    out.normal = normal;
    out.colour = colour;
    return out;
}

@fragment
fn fs_fill(in: VertexOut) -> @location(0) vec4<f32> {
    let v = normalize(u.eye.xyz - in.world);
    var n = normalize(in.normal);
    if dot(n, v) < 0.0 {
        n = -n; // two-sided: open meshes show their inside lit too
    }
    let l = normalize(u.light.xyz);
    let diffuse = max(dot(n, l), 0.0);
    let h = normalize(l + v);
    let specular = 0.2 * pow(max(dot(n, h), 0.0), 40.0);
    return vec4<f32>(in.colour * (0.18 + 0.82 * diffuse) + vec3<f32>(specular), 1.0);
}

@fragment
fn fs_wire(in: VertexOut) -> @location(0) vec4<f32> {
    return vec4<f32>(u.wire.rgb, 1.0);
}
