use trusurf_geometry::glam::DVec3;
use trusurf_geometry::project::{refine, ProjectOptions};
fn main() {
    let m = trusurf_iges::read_file(std::path::Path::new(
        "/work/shared/fixtures/sphere_r50_b128.igs",
    ))
    .unwrap();
    let s = &m.faces[0].surface;
    let p = DVec3::new(2.6246390900949574, -1.7610422047030787, 99.9);
    let o = ProjectOptions::default();
    for (u, v) in [
        (5.657, 3.07),
        (5.5, 2.88),
        (5.657066957629597, 3.072218513462146),
    ] {
        let r = refine(s, p, u, v, &o);
        println!("{u} {v} -> {:?}", r);
    }
    println!("{:?}", s.point(5.657066957629597, 3.072218513462146));
    println!("{:?} {:?}", s.domain(), s.knots());
}
