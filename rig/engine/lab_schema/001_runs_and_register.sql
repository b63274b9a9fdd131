-- Version 1 of the laboratory store: the runs of every rig, their results, the certificate register
-- with its one counter, and the certified scale factors per sensor (the calibration history).
CREATE TABLE runs (
    id TEXT PRIMARY KEY,
    rig TEXT NOT NULL,
    procedure TEXT NOT NULL,
    sensor TEXT,
    simulated BOOLEAN NOT NULL,
    started TIMESTAMPTZ NOT NULL,
    ended TIMESTAMPTZ,
    status TEXT NOT NULL,
    directory TEXT NOT NULL,
    message TEXT,
    received TIMESTAMPTZ NOT NULL DEFAULT now()
);
CREATE TABLE results (
    run_id TEXT NOT NULL REFERENCES runs (id) ON DELETE CASCADE,
    name TEXT NOT NULL,
    sensor TEXT,
    channel TEXT,
    value DOUBLE PRECISION,
    uncertainty DOUBLE PRECISION,
    unit TEXT,
    created TEXT NOT NULL,
    json JSONB NOT NULL,
    PRIMARY KEY (run_id, name)
);
-- one row: the last certificate number handed out; updated in the transaction that registers the
-- certificate, under a row lock, so a rolled-back issue leaves no gap (a SEQUENCE would)
CREATE TABLE certificate_counter (
    id INTEGER PRIMARY KEY CHECK (id = 1),
    last BIGINT NOT NULL
);
INSERT INTO certificate_counter VALUES (1, 0);
CREATE TABLE certificates (
    number TEXT PRIMARY KEY,
    seq BIGINT NOT NULL UNIQUE,
    serial TEXT NOT NULL,
    runs JSONB NOT NULL,
    issued TEXT NOT NULL,
    provisional BOOLEAN NOT NULL,
    certificate JSONB NOT NULL,
    registered TIMESTAMPTZ NOT NULL DEFAULT now()
);
CREATE TABLE calibration_history (
    certificate TEXT NOT NULL REFERENCES certificates (number),
    serial TEXT NOT NULL,
    channel TEXT NOT NULL,
    method TEXT NOT NULL,
    scale_factor DOUBLE PRECISION NOT NULL,
    expanded_uncertainty DOUBLE PRECISION NOT NULL,
    unit TEXT NOT NULL,
    calibration_start TEXT NOT NULL,
    calibration_end TEXT NOT NULL,
    issued TEXT NOT NULL,
    runs JSONB NOT NULL,
    PRIMARY KEY (certificate, channel, method)
);
CREATE INDEX calibration_history_serial ON calibration_history (serial, channel, calibration_end);
