"""Gossen Metrawatt METRAHIT 2x multimeter: the driver (:mod:`.driver`) and its two wire codecs,
send mode (:mod:`.send_mode`, the default) and polled BD232 (:mod:`.bd232`)."""

from drivers.metrahit.bd232 import BD232Codec
from drivers.metrahit.driver import CODECS, Metrahit, make_codec
from drivers.metrahit.reading import FUNC_TEMPERATURE, MeterReading, MultimeterCodec
from drivers.metrahit.send_mode import SendModeCodec

__all__ = ["CODECS", "FUNC_TEMPERATURE", "BD232Codec", "MeterReading", "Metrahit", "MultimeterCodec",
           "SendModeCodec", "make_codec"]
