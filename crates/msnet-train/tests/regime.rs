//! The regime a table calls for (`msnet_train::Regime::for_table`): the far one for grids that reach far and for
//! tables whose J² weight is peaked in a sliver of the grid, the near one otherwise.

use msnet_table::{Grid, Table};

/// Refreshed emphasis, 50 % energy draws and 40 000 steps of 1024 cells for grids beyond 200 mfp (lowfat milk's
/// 1030), J² weights alone and 40 000 steps of 256 below (whole milk's 60); the polar input map on both.
#[test]
fn the_regime_follows_the_grid_extent() {
    use msnet_weights::network::InputWarp;
    for (reach, warp) in [
        (60.0, InputWarp::Polar),
        (199.0, InputWarp::Polar),
        (1030.0, InputWarp::Polar),
    ] {
        let g = Grid::warped(reach, -reach, reach, [4, 6, 4, 2]);
        let table = Table::zeros([g.clone(), g.clone(), g]);
        let regime = msnet_train::Regime::for_table(&table);
        assert_eq!(regime.warp, warp, "reach {reach}");
        let refresh = if reach > 200.0 {
            msnet_train::EMPHASIS_REFRESH
        } else {
            0
        };
        assert_eq!(regime.emphasis_refresh, refresh, "reach {reach}");
        let energy = if reach > 200.0 { 0.5 } else { 0.0 };
        assert_eq!(regime.energy, energy, "reach {reach}");
        assert_eq!(regime.iterations, 40_000, "reach {reach}");
        let batch = if reach > 200.0 { 1024 } else { 256 };
        assert_eq!(regime.batch, batch, "reach {reach}");
        let jitter = if reach > 200.0 { 0.0 } else { 1.0 };
        assert_eq!(regime.jitter, jitter, "reach {reach}");
        assert_eq!(regime.average, msnet_train::AVERAGE, "reach {reach}");
        let huber = if reach > 200.0 {
            msnet_train::FAR_HUBER
        } else {
            f64::INFINITY
        };
        assert_eq!(regime.huber, huber, "reach {reach}");
    }
}

/// A grid that does not reach far gets the far regime when one channel's J² weight is a spike in a few cells (a
/// forward lobe), and keeps the near one when the weight is spread evenly over the cells; the share counted is
/// that of the cells holding 90 % of Σ measure × J² ([`msnet_train::PEAKED_CELLS`]).
#[test]
fn a_peaked_table_gets_the_far_regime_on_a_short_grid() {
    let g = Grid::warped(60.0, -60.0, 60.0, [8, 10, 4, 2]);
    let grids = [g.clone(), g.clone(), g];
    let n = grids[0].shape().iter().product::<usize>();
    let measures = Table::zeros(grids.clone()).cell_measures(0);
    // Even: every cell carries the same measure × J². Spike: channel 1 has its weight in three cells (under 2 %
    // of the 640), the other channels are even.
    let even: Vec<f32> = measures.iter().map(|m| (1.0 / m.sqrt()) as f32).collect();
    let mut spike = vec![0.0_f32; n];
    for (k, v) in [(17, 1.0_f32), (18, 0.5), (100, 0.25)] {
        spike[k] = v / (measures[k].sqrt() as f32);
    }
    let table = |channels: [&Vec<f32>; 3]| {
        let values: Vec<f32> = channels.iter().flat_map(|c| c.iter().copied()).collect();
        Table::from_parts(grids.clone(), values, vec![0.0; 3 * n]).unwrap()
    };
    let broad = table([&even, &even, &even]);
    assert!(!msnet_train::peaked(&broad) && !msnet_train::far_regime(&broad));
    assert_eq!(
        msnet_train::Regime::for_table(&broad).batch,
        msnet_train::NEAR_BATCH
    );
    let peaked = table([&even, &spike, &even]);
    assert!(msnet_train::peaked(&peaked) && !msnet_train::far_reaching(&peaked));
    let regime = msnet_train::Regime::for_table(&peaked);
    assert_eq!(
        (regime.batch, regime.jitter, regime.huber),
        (msnet_train::FAR_BATCH, 0.0, msnet_train::FAR_HUBER)
    );
    // The threshold is 2 % of the 640 cells, 12.8: with the weight even over 13 cells, 12 of them hold 90 % of it
    // (peaked); over 14 cells, 13 do (not peaked).
    for (cells, expect) in [(13, true), (14, false)] {
        let mut few = vec![0.0_f32; n];
        for k in 0..cells {
            few[k] = (1.0 / measures[k].sqrt()) as f32;
        }
        assert_eq!(
            msnet_train::peaked(&table([&few, &even, &even])),
            expect,
            "{cells} cells"
        );
    }
}
