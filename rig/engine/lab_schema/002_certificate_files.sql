-- Version 2: each certificate's files with their SHA-256 (so an auditor can check a PDF against the
-- register), and the per-sensor run listing read in start order.
ALTER TABLE certificates ADD COLUMN files JSONB NOT NULL DEFAULT '{}'::jsonb;
CREATE INDEX runs_sensor_started ON runs (sensor, started);
