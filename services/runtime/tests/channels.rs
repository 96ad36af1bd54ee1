//! The runtime's channel helpers over real iceoryx2 shared memory (one process, two nodes).

use std::time::Duration;

use cairn_runtime::{Deployment, PublishError, Runtime};
use shared_types::channels::{JOINT_COMMAND, PULSE_FAST};

fn deployment(tag: &str) -> Deployment {
    Deployment::new(&format!("rt-{tag}-{}", std::process::id())).unwrap()
}

#[test]
fn samples_arrive_stamped_and_wake_the_reader() {
    let d = deployment("wake");
    {
        let b = Runtime::new(d.clone(), "reader").unwrap();
        let reader = b.subscriber(&PULSE_FAST).unwrap();
        let dw = d.clone();
        let (tx, rx) = std::sync::mpsc::channel();
        let (done_tx, done_rx) = std::sync::mpsc::channel::<()>();
        // iceoryx2 ports are not Send: the writer lives entirely in its thread.
        let t = std::thread::spawn(move || {
            let a = Runtime::new(dw, "writer").unwrap();
            let mut writer = a.publisher(&PULSE_FAST).unwrap();
            tx.send(a.writer_id()).unwrap();
            std::thread::sleep(Duration::from_millis(20));
            for i in 0..3u64 {
                writer.publish(|p| p.counter = i + 1).unwrap();
            }
            // Samples live in the writer's segment: keep it until they are read.
            done_rx.recv().unwrap();
            writer.sent()
        });
        let writer_id = rx.recv().unwrap();
        assert!(reader.wait(Duration::from_secs(5)), "no wake-up arrived");
        let mut got = Vec::new();
        let deadline = std::time::Instant::now() + Duration::from_secs(5);
        while got.len() < 3 && std::time::Instant::now() < deadline {
            while let Some(s) = reader.receive() {
                assert_eq!(s.header.writer_id, writer_id);
                assert!(s.header.stamp_ns > 0);
                got.push((s.header.seq, s.counter));
            }
            reader.wait(Duration::from_millis(50));
        }
        done_tx.send(()).unwrap();
        assert_eq!(t.join().unwrap(), 3);
        assert_eq!(got, vec![(1, 1), (2, 2), (3, 3)]);
        assert_eq!(reader.stats().gaps, 0);
        assert!(!reader.wait(Duration::from_millis(10)), "woken with nothing published");
    }
    d.remove_all_files().unwrap();
    assert!(d.leftover_files().is_empty());
}

#[test]
fn an_invalid_sample_is_refused_by_the_publisher_and_never_sent() {
    let d = deployment("nan");
    {
        let rt = Runtime::new(d.clone(), "controller").unwrap();
        let reader = rt.subscriber(&JOINT_COMMAND).unwrap();
        let mut writer = rt.publisher(&JOINT_COMMAND).unwrap();
        let err = writer
            .publish(|c| {
                c.len = 12;
                c.tau_ff_nm[5] = f64::NAN;
            })
            .unwrap_err();
        assert!(matches!(err, PublishError::Invalid { .. }));
        assert_eq!(err.to_string(), "refused to publish on `controller/joint_command`: JointCommand.tau_ff_nm[5] is NaN, not a finite number");
        assert!(reader.receive().is_none());
        assert_eq!(writer.sent(), 0);
        writer.publish(|c| c.len = 12).unwrap();
        assert_eq!(reader.receive().map(|c| c.header.seq), Some(1));
    }
    d.remove_all_files().unwrap();
}
