use clutch_model::*;
fn main() {
    for name in ["clean", "realistic"] {
        let sc = Scenario::by_name(name).unwrap();
        let t0 = std::time::Instant::now();
        let mut s = RunSummary::default();
        let mut last = None;
        for smp in sc.simulate().unwrap() { s.add(&smp); if smp.k % 25000 == 1200 { println!("{:?}", smp); } last = Some(smp); }
        println!("{name}: {:?} {:?} in {:?}", s, last, t0.elapsed());
    }
}
