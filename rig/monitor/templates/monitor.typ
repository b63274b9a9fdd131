// Sixcal state-of-health report of one deployed sensor: the layout, separate from the code.
// Every value comes from report.json (the monitor's station summary and flags); figures are SVG beside it.
#let data = json(sys.inputs.at("data", default: "report.json"))
#let s = data.summary
#set page(paper: "a4", margin: (x: 18mm, y: 16mm),
  footer: context [#text(size: 7pt, fill: luma(110))[Sixcal rig monitor #h(1fr) #s.network.#s.station.#s.location #h(1fr) page #counter(page).display()]])
#set text(size: 9pt)
#let section(title) = block(above: 1.0em, below: 0.5em, text(size: 11pt, weight: "bold", fill: rgb("#0b3d6b"), title))

#text(size: 15pt, weight: "bold")[State of health: #s.network.#s.station.#s.location]

#table(columns: (34%, 1fr), stroke: none, inset: (x: 0pt, y: 2pt),
  [Span], [#s.first_day to #s.last_day (#s.days days)],
  [Certificate], [#data.certificate (StationXML #data.inventory)],
  [Days flagged], [#s.flagged_days.len() of #s.days],
)

#section[Flagged days]
#if data.flags.len() == 0 [No day flagged.] else [
  #table(columns: (18%, 1fr), stroke: 0.4pt + luma(180), inset: 4pt,
    [*Day*], [*Reasons*],
    ..data.flags.map(f => ([#f.day], [#f.reasons.join("; ")])).flatten())
]

#section[Trends over the span (days not flagged for the metric)]
#table(columns: (12%, 1fr, 18%, 22%), stroke: 0.4pt + luma(180), inset: 4pt,
  [*Channel*], [*Metric*], [*Days*], [*Change over the span*],
  ..s.trends.filter(t => t.metric.starts-with("apparent") or t.metric == "PSD excess").map(t => (
    [#t.channel], [#t.metric], [#t.days],
    [#if t.unit == "1" [#calc.round(t.change_over_span * 100, digits: 3) %] else [#calc.round(t.change_over_span, digits: 2) #t.unit]],
  )).flatten())

#section[Metrics over time (flagged days shaded red)]
#for f in data.figures [
  #image(f + ".svg", width: 100%)
]
