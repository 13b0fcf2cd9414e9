// The lessons of chapter 7, in order: the index page and the previous/next
// links are both built from this one list. A lesson is one entry: its slug
// (NN-slug.html), title, summary and the suites its exercises grade (the
// index shows a lesson done when each of them was solved once).
export const LESSONS = [
  { slug: "01-hello-world-3d", title: "Hello World 3D, recapped", exercises: ["rbt_inverse"],
    summary: "The modelview matrix E⁻¹O, the normal matrix, diffuse and specular light — with the live view and its matrices updating as you drag." },
  { slug: "02-moving-things", title: "Moving things", exercises: ["mixed_frame"],
    summary: "The motion callback: the auxiliary frame A = (O)_T(E)_R and O ← A M A⁻¹ O, for object, eye and ego motion." },
  { slug: "03-quaternion-units", title: "The quaternion units", exercises: ["multiply"],
    summary: "i² = j² = k² = ijk = −1: an interactive multiplication table, and two rotations composed in both orders." },
  { slug: "04-why-not-matrices-or-euler", title: "Why not matrices or Euler angles?", exercises: ["to_matrix"],
    summary: "The same two keyframes by matrix lerp, XYZ Euler, slerp and lerp side by side: squashed cubes and frame-dependent paths." },
  { slug: "05-representation", title: "The representation", exercises: ["make_rotation"],
    summary: "A rotation of θ about k̂ is [cos θ/2, sin θ/2 k̂]: q and −q, θ + 2π, the identity and the flip, unit norm." },
  { slug: "06-operations", title: "Operations", exercises: ["apply", "inverse"],
    summary: "The product is composition, the unit inverse is the conjugate, and q[0,c]q⁻¹ rotates a vector step by step." },
  { slug: "07-power-and-cycles", title: "Power and cycles", exercises: ["pow", "cn"],
    summary: "q^α as α slides, where atan2 puts the angle, and conditional negation: the long way round without cn, the short way with it." },
  { slug: "08-slerp", title: "Slerp", exercises: ["slerp"],
    summary: "The power form and the sine formula agree; the four components trace a great circle in R⁴ at constant angular speed." },
  { slug: "09-lerp", title: "Lerp", exercises: ["lerp"],
    summary: "Lerp and normalize against slerp: nearly the same path, not quite the same speed; blending n rotations with weights." },
  { slug: "10-rigid-body-transforms", title: "Rigid body transforms", exercises: ["rbt_multiply", "do_m_to_o_wrt_a", "rbt_interpolate"],
    summary: "Interpolating frames: lerp the translation, slerp the rotation; left- but not right-invariant, with the origin's path drawn." },
  { slug: "11-arcball", title: "The arcball", exercises: ["arcball"],
    summary: "Drag on the sphere: the rotation [0,v₁][0,−v₀] turns twice the arc, and a closed drag loop comes back to the start." },
  { slug: "12-the-code", title: "The code", exercises: ["rbt_apply"],
    summary: "q1*q2, inv(q), q*c, makeRotation, pow and slerp as Python calls and as REST calls you can copy — then grade your own pow and slerp with quatlab check." },
  { slug: "13-keyframe-animation", title: "Keyframe animation", exercises: ["rbt_interpolate", "slerp"],
    summary: "The course's animator: keyframes played by lerp and slerp, then Catmull-Rom with its control points d and e drawn by de Casteljau, angular speed against time, your own d and your own Catmull-Rom, and the bad ideas in the live view." },
];

export function lessonIndex(slug) {
  return LESSONS.findIndex((l) => l.slug === slug);
}

export function lessonUrl(lesson, extra = "") {
  return `/lessons/${lesson.slug}.html${extra}`;
}
