//! The paper's numbers (`docs/cases.md`, "What a reproduction is judged against": Table 2, Table 3 and the headline results)
//! to set beside a run's.

/// One row of Table 2, with the Table 3 and text numbers where given.
#[derive(Debug, Clone, Copy)]
pub struct PaperCase {
    /// Roman numeral.
    pub case: &'static str,
    /// σ3 (MPa).
    pub sigma3_mpa: f64,
    /// RVE type.
    pub rve: &'static str,
    /// Mean cohesion (GPa).
    pub cohesion_gpa: f64,
    /// Initial porosity of the RVE.
    pub porosity: f64,
    /// Contacts of the RVE.
    pub contacts: u32,
    /// Heterogeneity.
    pub heterogeneity: &'static str,
    /// The band pattern observed.
    pub band: &'static str,
    /// C* (MPa), Table 3.
    pub c_star_mpa: Option<f64>,
    /// Band I tilt to the horizontal (deg), Table 3.
    pub band_i: Option<f64>,
    /// Band II tilt to the horizontal (deg), Table 3.
    pub band_ii: Option<f64>,
    /// Band angle to σ1 (deg) quoted in the text.
    pub to_sigma1: Option<f64>,
    /// Yield (first peak) ε1 (%) quoted in the text.
    pub yield_eps1_pct: Option<f64>,
    /// ε1 (%) of the debonding peak quoted in the text.
    pub debond_peak_eps1_pct: Option<f64>,
    /// ε1 (%) at which the paper reports its band (Case II 4.2, XI 3.4);
    /// None: the paper gives no strain (the clearest band is used).
    pub band_eps1_pct: Option<f64>,
    /// ε1 (%) of the paper's contour maps of this case (Figs. 7, 8, 10, 14).
    pub map_eps1_pct: &'static [f64],
}

#[allow(clippy::too_many_arguments)]
const fn row(
    case: &'static str,
    sigma3_mpa: f64,
    rve: &'static str,
    cohesion_gpa: f64,
    porosity: f64,
    contacts: u32,
    heterogeneity: &'static str,
    band: &'static str,
) -> PaperCase {
    PaperCase {
        case,
        sigma3_mpa,
        rve,
        cohesion_gpa,
        porosity,
        contacts,
        heterogeneity,
        band,
        c_star_mpa: None,
        band_i: None,
        band_ii: None,
        to_sigma1: None,
        yield_eps1_pct: None,
        debond_peak_eps1_pct: None,
        band_eps1_pct: None,
        map_eps1_pct: &[],
    }
}

const fn t3(mut c: PaperCase, c_star: f64, i: Option<f64>, ii: Option<f64>) -> PaperCase {
    c.c_star_mpa = Some(c_star);
    c.band_i = i;
    c.band_ii = ii;
    c
}

/// Table 2 of the paper with Table 3 and the text's numbers.
pub const TABLE2: [PaperCase; 13] = [
    {
        let mut c = row(
            "I",
            10.0,
            "A",
            5.0,
            0.380,
            1140,
            "normal, c_v = 0.05",
            "discrete CB",
        );
        c.yield_eps1_pct = Some(1.8);
        c.debond_peak_eps1_pct = Some(1.9);
        c.map_eps1_pct = &[1.8, 1.9, 2.5, 4.5];
        c
    },
    {
        let mut c = row(
            "II",
            1.0,
            "A",
            5.0,
            0.393,
            1141,
            "normal, c_v = 0.05",
            "shear-enhanced CB",
        );
        c.to_sigma1 = Some(53.0);
        c.band_eps1_pct = Some(4.2);
        c.map_eps1_pct = &[4.2];
        c
    },
    {
        let mut c = row(
            "III",
            10.0,
            "A",
            9.0,
            0.380,
            1140,
            "homogeneous",
            "compaction front",
        );
        c.map_eps1_pct = &[4.2, 4.8];
        c
    },
    t3(
        row(
            "IV",
            1.0,
            "A",
            5.0,
            0.393,
            1141,
            "two weak points (4.5)",
            "cross bands, CSB + SCB",
        ),
        8.7,
        Some(-32.0),
        Some(49.0),
    ),
    t3(
        row(
            "V",
            2.0,
            "A",
            5.0,
            0.392,
            1141,
            "two weak points",
            "cross bands, CSB + SCB",
        ),
        9.6,
        Some(-29.0),
        Some(42.0),
    ),
    t3(
        row(
            "VI",
            5.0,
            "A",
            5.0,
            0.387,
            1140,
            "two weak points",
            "cross bands, CSB + SCB",
        ),
        12.1,
        Some(-30.0),
        Some(40.0),
    ),
    t3(
        row("VII", 7.5, "A", 5.0, 0.384, 1140, "two weak points", "SCB"),
        14.0,
        None,
        Some(34.0),
    ),
    t3(
        row(
            "VIII",
            10.0,
            "A",
            5.0,
            0.380,
            1140,
            "two weak points",
            "single CB",
        ),
        15.6,
        None,
        Some(14.0),
    ),
    t3(
        row(
            "IX",
            15.0,
            "A",
            5.0,
            0.372,
            1152,
            "two weak points",
            "cross bands, CB",
        ),
        18.7,
        Some(-26.0),
        Some(21.0),
    ),
    t3(
        row(
            "X",
            20.0,
            "A",
            5.0,
            0.365,
            1165,
            "two weak points",
            "single CB",
        ),
        22.8,
        Some(-12.0),
        None,
    ),
    {
        let mut c = row(
            "XI",
            10.0,
            "B",
            5.0,
            0.273,
            1231,
            "homogeneous",
            "compactive shear band",
        );
        c.to_sigma1 = Some(45.0);
        c.band_eps1_pct = Some(3.4);
        c.map_eps1_pct = &[3.4];
        c
    },
    row("XII", 10.0, "B", 5.0, 0.273, 1231, "two weak points", "CSB"),
    row(
        "XIII",
        100.0,
        "B",
        5.0,
        0.226,
        1359,
        "two weak points",
        "CB, vanishing rapidly",
    ),
];

/// The paper's case by its numeral (case-insensitive, "Case IV" accepted).
pub fn case(name: &str) -> Option<&'static PaperCase> {
    let n = name.trim();
    let n = n
        .strip_prefix("Case ")
        .or_else(|| n.strip_prefix("case "))
        .unwrap_or(n)
        .trim();
    TABLE2.iter().find(|c| c.case.eq_ignore_ascii_case(n))
}
