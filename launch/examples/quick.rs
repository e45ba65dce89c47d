fn main() {
    let p = std::env::args().nth(1).unwrap();
    let sc = hil_common::Scenario::from_file(std::path::Path::new(&p)).unwrap();
    let r = hil_launch::sim::simulate(&sc).unwrap();
    for k in [
        0usize, 1, 2, 10, 100, 499, 500, 600, 800, 813, 814, 900, 1300, 1333, 1334, 1500, 1999,
    ] {
        if let Some(row) = r.rows.get(k) {
            println!("{k} {:?}", row);
        }
    }
    println!("{:?} {:?}", r.indices, r.diverged_at_s);
}
