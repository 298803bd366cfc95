"""Speech in and out: recognisers (``asr``), audio from WAV files and the microphone (``audio``),
the domain's grammar for the recognisers (``grammar``), and questions said aloud (``out``)."""
