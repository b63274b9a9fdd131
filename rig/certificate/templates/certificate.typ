// Sixcal calibration certificate: the layout, separate from the code.
// A lab edits this file (letterhead, logo, wording) without touching Python. Every value comes from
// certificate.json (the certificate model); the figures are SVG files beside it. Files placed next to
// this template (a logo, say) are copied along, so `image("logo.png")` works.
#let data = json(sys.inputs.at("data", default: "certificate.json"))
#let lab-letterhead = [*Sixcal calibration laboratory* #h(0.5em) #text(size: 8pt, fill: luma(90))[#data.laboratory.name]]

// ---------------------------------------------------------------- helpers
#let dash = "–"
#let opt(x) = if x == none { dash } else { x }
// a number to n significant digits, as 1.23 × 10⁻³ outside 0.01 … 10⁵
#let sig(x, n: 3) = {
  if x == none { return dash }
  if x == 0 { return "0" }
  let e = calc.floor(calc.log(calc.abs(x)))
  if e >= -2 and e <= 5 {
    let d = calc.max(n - 1 - e, 0)
    return str(calc.round(x, digits: d))
  }
  let m = x / calc.pow(10.0, e)
  [#calc.round(m, digits: n - 1) × 10#super[#str(e).replace("-", "−")]]
}
#let withunit(x, unit) = if x == none { dash } else [#sig(x) #unit]
#let signed(x, n: 3) = if x == none { dash } else if x >= 0 { [+#sig(x, n: n)] } else { [#sig(x, n: n)] }
#let verdict(v) = {
  let col = if v == "pass" { rgb("#1a7f37") } else if v == "fail" { rgb("#cf222e") } else { rgb("#9a6700") }
  box(fill: col.lighten(80%), inset: (x: 4pt, y: 2pt), radius: 2pt, text(fill: col, weight: "bold", upper(v)))
}
#let section(title) = block(above: 1.1em, below: 0.6em, text(size: 11pt, weight: "bold", fill: rgb("#0b3d6b"), title))
#let kv(..pairs) = table(columns: (32%, 1fr), stroke: none, inset: (x: 0pt, y: 2.5pt),
  ..pairs.pos().map(((k, v)) => (text(fill: luma(80), k), v)).flatten())
#let grid-table(columns: auto, header: (), ..rows) = table(
  columns: columns, stroke: 0.4pt + luma(180), inset: 4pt,
  fill: (_, y) => if y == 0 { luma(235) },
  table.header(..header.map(h => text(weight: "bold", h))), ..rows)

// ---------------------------------------------------------------- page
// a certificate of a run that had not ended says so on every page: in the header and across the page
// (in the foreground, translucent: the figures would hide a background)
#let provisional = data.at("provisional", default: none)
#let provisional-red = rgb("#cf222e")
#set document(title: "Calibration Certificate " + data.number)
#set text(font: "Libertinus Serif", size: 9pt, lang: "en")
#set par(justify: false)
#set page(
  paper: "a4",
  margin: (x: 1.8cm, top: 2.4cm, bottom: 2.2cm),
  header: [
    #if provisional != none [#text(fill: provisional-red, weight: "bold")[#provisional] \ ]
    #lab-letterhead #h(1fr) Certificate #strong(data.number) #line(length: 100%, stroke: 0.5pt)],
  foreground: if provisional != none {
    align(center + horizon, rotate(-50deg, text(size: 72pt, weight: "bold",
      fill: provisional-red.transparentize(85%))[PROVISIONAL]))
  },
  footer: context [
    #line(length: 100%, stroke: 0.5pt)
    #text(size: 8pt)[Certificate #data.number #h(1fr) Sixcal #data.software.version
      #h(1fr) page #counter(page).display() of #counter(page).final().first()]
  ],
)

#align(center)[
  #text(size: 20pt, weight: "bold")[#data.title] \
  #v(0.2em)
  #text(size: 12pt)[No. #strong(data.number)]
]
#if provisional != none [
  #block(fill: provisional-red.lighten(88%), stroke: 0.8pt + provisional-red, inset: 6pt, width: 100%, radius: 2pt)[
    #text(fill: provisional-red, weight: "bold")[#provisional.] The certificate was issued before the run
    ended; its results may change, and it is not entered in the calibration history.]
]
#if data.laboratory.simulated [
  #block(fill: rgb("#fff4d6"), inset: 6pt, width: 100%, radius: 2pt)[
    *Simulated rig.* The values describe the built-in simulator, not a physical item.]
]

#section[Laboratory, item and dates]
#kv(
  ("Laboratory", [#data.laboratory.at("organisation", default: none) \ #text(size: 8pt, data.laboratory.at("address", default: none))]),
  ("Accreditation", if data.laboratory.at("accreditation", default: none) == none { "not accredited" } else { data.laboratory.accreditation }),
  ("Rig", data.laboratory.name),
  ("Place of calibration", [#data.laboratory.site (#sig(data.laboratory.latitude_deg, n: 6)° N,
    #sig(data.laboratory.longitude_deg, n: 6)° E, #data.laboratory.height_m m)]),
  ("Customer", if data.item.at("customer", default: none) == none { dash } else { data.item.customer }),
  ("Item received", if data.item.at("received", default: none) == none { dash } else { data.item.received }),
  ("Item", [#data.item.manufacturer #data.item.model, serial #strong(data.item.serial)]),
  ("Channels connected", data.item.channels.join(", ")),
  ("Channels not connected ('nc')", if data.item.not_connected.len() == 0 { "none" } else { data.item.not_connected.join(", ") }),
  ("Recordings", [SEED #data.item.station, SDS archive of each run]),
  ("Condition", data.item.condition),
  ("Calibration", [#data.dates.calibration_start.slice(0, 19) to #data.dates.calibration_end.slice(0, 19) UTC]),
  ("Date of issue", data.dates.issued),
)

#section[Methods and procedures]
#grid-table(columns: (auto, 1fr, auto, auto, 1fr),
  header: ("Run", "Procedure", "Rev.", "Status", "Deviations"),
  ..data.procedures.map(p => (text(size: 7pt, p.run_id), [#p.procedure \ #text(size: 7pt, p.title)], p.revision,
    p.status, if p.deviations.len() == 0 { "none" } else { p.deviations.join("; ") })).flatten())
Methods (Murray-Bergquist et al. 2021, section 2): FOG scale factor from tilt-table steps (both sensor
positions pooled) and against the earth's rotation; accelerometer scale factor from step-table steps and
against local gravity; self-noise by Allan deviation and Welch PSD. Deviations: parameters changed from
the procedure's defaults, and values other than the reference method's. Methods beyond the reference
method, where a run used them, are named so.

#section[Reference equipment]
#grid-table(columns: (auto, 1fr, auto, auto, auto),
  header: ("Reference", "Description", "Certificate", "Due", "Uncertainty"),
  ..data.references.map(r => (r.name, [#r.description #if r.serial != "" [(#r.serial)]], r.certificate,
    if r.valid_at_calibration { r.calibration_due } else { text(fill: red)[#r.calibration_due (overdue)] },
    r.uncertainty)).flatten())

#section[Environmental conditions]
#if data.environment.n_readings > 0 [
  Temperature at the sensor (#data.environment.source, #data.environment.n_readings readings):
  mean #sig(data.environment.mean) °C, range #sig(data.environment.minimum) … #sig(data.environment.maximum) °C.
] else [ #data.environment.source ]

#section[Results: scale factors]
#grid-table(columns: (auto, auto, 1fr, auto, auto, 1fr, auto),
  header: ("Axis", "Method", "Scale factor ± U (k = 2)", "n", "s", "Second method", [Δ / U#sub[c]]),
  ..data.results.map(a => (
    strong(a.channel), a.primary.method, [*#a.primary.result* #text(size: 7pt, a.primary.unit)],
    str(a.primary.n), sig(a.primary.std),
    if a.secondary == none { dash } else [#a.secondary.method: #a.secondary.result],
    if a.at("difference_text", default: none) == none { dash } else [#a.difference_text],
  )).flatten())
#text(size: 8pt)[Δ: primary − second method in the same unit; in brackets Δ divided by √(U₁² + U₂²)
(|Δ/U#sub[c]| ≤ 1: the methods agree). #data.uncertainty_statement]

#text(size: 8pt)[*Conditions of each result:* #data.results.map(a => (a.primary, a.secondary).filter(m => m != none and m.at("conditions", default: "") != "").map(m => [#a.channel #m.method: #m.conditions]).join("; ")).filter(x => x != none).join("; ").]

#if data.not_calibrated.len() > 0 [ Connected but not calibrated in these runs: #data.not_calibrated.join(", ").]
#for a in data.results {
  for m in (a.primary, a.secondary) {
    if m != none and m.positions.len() > 1 {
      list(text(size: 8pt)[#a.channel #m.method, parts pooled:
        #m.positions.map(p => [#p.label #sig(p.scale_factor, n: 6) (n = #p.n)]).join(", "). #m.notes.join(" ")])
    }
  }
}
#figure(image("results.svg", width: 100%), caption: [Scale factors with U (k = 2) as deviation from the nominal; grey: the tolerance of the limits file.])
#if data.other_results.len() > 0 [
  Results not assigned to one axis:
  #for m in data.other_results [ #m.channel, #m.method: *#m.result* #m.unit (#m.n sections). ]
]

#if data.at("tempcos", default: ()).len() > 0 [
  #block(breakable: false)[
  #section[Scale factor against temperature]
  The temperature sweep's scale factors at the reference thermometer's mean temperature of each (not
  pooled into the calibration above), and the slope of a straight line weighted by their repeatability;
  U (k as stated) includes the share the common Type B lines give the slope.]
  #for c in data.tempcos [
    #block(breakable: false)[
      *#c.channel*: temperature coefficient *#signed(c.slope, n: 3) ± #sig(c.expanded_uncertainty, n: 2)* #text(size: 7pt, c.unit) per K
      (#signed(c.relative_ppm_per_k, n: 3) ± #sig(c.relative_expanded_ppm_per_k, n: 2) ppm/K, k = #sig(c.k, n: 3), ν = #c.dof,
      #sig(c.scale_factor_at_mean, n: 6) at #sig(c.mean_temperature, n: 3) °C)
      #grid-table(columns: (auto, auto, auto),
        header: ("Temperature (°C)", "Scale factor", "u (repeatability)"),
        ..c.points.map(p => (sig(p.temperature, n: 4), sig(p.scale_factor, n: 6), sig(p.u_type_a, n: 2))).flatten())
    ]
  ]
]

#section[Uncertainty budgets]
#for a in data.results {
  for m in (a.primary, a.secondary) {
    if m != none and m.budget != none {
      block(breakable: false)[
        *#m.budget.measurand* — #m.result #m.unit, u#sub[c] = #sig(m.budget.combined),
        ν#sub[eff] = #if m.budget.dof_eff == none or m.budget.dof_eff > 1e4 { "∞" } else { str(calc.round(m.budget.dof_eff)) }, k = #m.budget.k
        #grid-table(columns: (1fr, auto, auto, auto, auto, auto),
          header: ("Component", "Type", "Quoted", "Distribution", "Contribution", "Relative"),
          ..m.budget.components.map(c => (text(size: 8pt, c.name), c.type, [#sig(c.quoted) #if c.unit != "1" { text(size: 7pt, c.unit) }],
            c.distribution, sig(c.contribution), sig(c.relative, n: 2))).flatten())
      ]
    }
  }
}

#section[Noise]
// a fitted noise figure: value ± U (k = 2), "< bound" where the recording cannot resolve the term, or
// a value read at a slope (results analysed before the fit), marked so
#let noisefig(f, unit) = if f == none { dash } else if f.kind == "read off" [
  #f.result #unit #text(size: 7pt)[(read off)]] else [#f.result #unit]
#let taurange(f) = if f == none or f.at("tau_range", default: none) == none { dash } else [
  #sig(f.tau_range.at(0))–#sig(f.tau_range.at(1))]
#if data.noise.values.len() == 0 [ No self-noise recording in these runs. ] else [
  #grid-table(columns: (auto, 1fr, 1fr, auto, 1fr, auto),
    header: ("Axis", "ARW / VRW ± U", "Bias instability ± U", [τ of B (s)], "RRW ± U", "Samples"),
    ..data.noise.values.map(v => (strong(v.channel), noisefig(v.arw, v.arw_unit),
      noisefig(v.bias_instability, v.bias_unit), taurange(v.bias_instability), noisefig(v.rrw, v.rrw_unit),
      str(v.n_samples))).flatten())
  #text(size: 8pt)[Read at a slope, as the paper does (for comparison): #data.noise.values.map(v => [#v.channel
    N #withunit(v.at("read_off_arw", default: none), v.arw_unit), B #withunit(v.at("read_off_bias_instability", default: none), v.bias_unit)#if v.at("bias_instability_tau", default: none) != none [ at τ#sub[min] #sig(v.bias_instability_tau) s]]).join("; ").]
  #text(size: 8pt)[Dominant noise at the shortest τ: #data.noise.values.filter(v => v.at("short_tau_noise", default: none) != none).map(v => [#v.channel #v.short_tau_noise (τ #sig(v.short_tau_range.at(0))–#sig(v.short_tau_range.at(1)) s)]).join("; ").]
  #text(size: 8pt)[Recording: #data.noise.values.first().segments.
    #let longer = data.noise.values.filter(v => v.at("bias_instability_source", default: none) != none)
    #if longer.len() > 0 [Bias instability from the longest quiet recording: #longer.map(v => [#v.channel #v.bias_instability_source (#v.bias_instability_samples samples)]).join("; ").]]
  #text(size: 8pt)[Convention: #data.noise.convention. U is the expanded uncertainty (k = 2); "<" is a
  95 % upper bound, with the τ that constrain it; a dash: the result holds no such term.
  #if data.noise.at("scaled_by", default: (:)).len() > 0 [In the certified scale factors of this certificate
  (the analyses used the inventory's: #data.noise.scaled_by.pairs().map(((ch, r)) => [#ch ×#sig(r, n: 5)]).join(", ")).]]
]
#figure(image("allan.svg", width: 100%), caption: [Allan (solid, 68 % confidence band) and modified Allan (dashed) deviation.])
#figure(image("psd.svg", width: 100%), caption: [Self-noise √PSD (Welch, Hann, 70 % overlap).])
#figure(image("temperature.svg", width: 100%), caption: [Self-noise against temperature at the band nearest 1 Hz, with the linear fit.])
#figure(image("ord.svg", width: 100%), caption: [Operating range diagram: half-octave band-RMS self-noise against the RMS of a full-scale sine.
  #if data.noise.ord.len() > 0 { data.noise.ord.first().convention }])

#section[Conformity]
#grid-table(columns: (auto, 1fr, auto, auto, auto, auto),
  header: ("Axis", "Quantity", "Value", "Limits", "Guard band w", "Verdict"),
  ..data.conformity.map(c => (strong(c.channel), c.quantity,
    [#c.result #text(size: 7pt, c.unit)],
    [#if c.lower != none [#sig(c.lower, n: 6) … ]#if c.upper != none [#if c.lower == none [≤ ]#sig(c.upper, n: 6)]],
    c.guard_band_text, verdict(c.verdict))).flatten())
*Decision rule.* #data.decision_rule \
#text(size: 8pt)[Limits: #data.limits_file (SHA-256 #data.limits_sha256.slice(0, 16)…).]

#section[Previous calibration and drift]
#if data.at("reissue_of", default: none) != none [ This certificate re-issues #data.reissue_of from the same
  runs: it replaces no calibration and adds no drift to the calibration history. ]
#if data.previous.len() == 0 [ No previous calibration of this sensor in the calibration history. ] else [
  #grid-table(columns: (auto, auto, auto, auto, auto, auto),
    header: ("Axis", "Previous certificate", "Ended", "Previous value ± U", "Drift (per year)", [Drift / U#sub[c]]),
    ..data.previous.map(p => (p.channel, p.certificate, p.calibration_end.slice(0, 10),
      p.result, [#signed(p.drift) (#signed(p.drift_per_year))], opt(p.drift_en_text))).flatten())
]

#if data.at("beyond", default: none) != none {
  let b = data.beyond
  section[Beyond the reference method]
  [#b.statement]
  if b.horizontal_accelerometers.len() > 0 {
    grid-table(columns: (auto, 1fr, auto, auto),
      header: ("Axis", "Method", "Scale factor ± U (k = 2)", "Steps"),
      ..b.horizontal_accelerometers.map(a => (strong(a.channel), text(size: 8pt, a.method),
        [#a.result #text(size: 7pt, a.unit)], str(a.n))).flatten())
  }
  for m in b.matrices {
    block(breakable: false)[
      *#m.triad sensitivity matrix* — #text(size: 8pt, m.method). Misalignment m#sub[ij] of sensing axis i towards
      input axis j (mrad, ± U with k = 2); diagonal: #m.channels.map(c => [#c #sig(m.diagonal.at(c, default: none), n: 6)]).join(", ").
      #grid-table(columns: (auto, auto, auto, 1fr),
        header: ("Sensing axis", "Input axis", "m (mrad) ± U", "From"),
        ..m.misalignment.map(e => (e.row, e.column, [#signed(e.value_mrad, n: 3) ± #sig(e.expanded_mrad, n: 2)],
          text(size: 8pt, e.source))).flatten())
    ]
  }
  if b.biases.len() > 0 {
    block(breakable: false)[
      *Gyro bias and earth-rate scale factor from several orientations* — #text(size: 8pt, b.biases.first().method).
      #grid-table(columns: (auto, auto, auto, auto, auto),
        header: ("Axis", "Scale factor ± U", "Bias (deg/h) ± U", "One orientation (bias left in)", "Positions"),
        ..b.biases.map(g => (strong(g.channel), [#sig(g.scale_factor, n: 6) ± #sig(g.scale_factor_expanded, n: 2)],
          [#signed(g.bias_deg_h, n: 3) ± #sig(g.bias_expanded_deg_h, n: 2)], sig(g.single_position_scale_factor, n: 6),
          str(g.n_positions))).flatten())
    ]
  }
  if b.accelerometer_biases.len() > 0 {
    block(breakable: false)[
      *Accelerometer bias and scale factor from the six faces* — #text(size: 8pt, b.accelerometer_biases.first().method).
      #grid-table(columns: (auto, auto, auto, auto),
        header: ("Axis", "Scale factor ± U", "Bias (mg) ± U", "Faces"),
        ..b.accelerometer_biases.map(a => (strong(a.channel), [#sig(a.scale_factor, n: 6) ± #sig(a.scale_factor_expanded, n: 2)],
          [#signed(a.bias_mg, n: 3) ± #sig(a.bias_expanded_mg, n: 2)], str(a.n_positions))).flatten())
    ]
  }
  if b.crosschecks.len() > 0 {
    block(breakable: false)[
      *Tilt cross-check, gyro angle against asin(Δa/g)* — #text(size: 8pt, b.crosschecks.first().method).
      #grid-table(columns: (auto, auto, auto, auto, auto, auto),
        header: ("Gyro", "Accelerometer", "Steps", "Flagged", [max |d|/U], "Verdict"),
        ..b.crosschecks.map(c => (c.gyro, c.accelerometer, str(c.n_steps), str(c.n_flagged), sig(c.worst, n: 2),
          c.verdict)).flatten())
    ]
  }
}

#section[Traceability and statements]
#data.traceability

#for s in data.statements [- #s \ ]

#section[Software and data]
Software: #data.software.name #data.software.version #if "git" in data.software [(git #data.software.git)].
SHA-256 of each procedure as run and of every raw data file:
#set text(size: 6.5pt)
#grid-table(columns: (1fr, auto, auto),
  header: ("File", "SHA-256", "Bytes"),
  ..data.procedures.map(p => (p.run_id + "/procedure.yaml", raw(p.sha256), dash)).flatten(),
  ..data.data_files.map(f => (f.path, raw(f.sha256), str(f.bytes))).flatten())
#set text(size: 9pt)

#section[Signatures]
#grid(columns: (1fr, 1fr), gutter: 2cm,
  ..data.signatories.map(s => [#v(1.2cm) #line(length: 100%, stroke: 0.5pt) #s.role #if s.name != "" [: #s.name] \ Date:]))

#v(1em)
#align(center, text(weight: "bold")[— End of certificate #data.number —])
