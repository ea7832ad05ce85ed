"""Reads an MCAP file with the official Python reader's default `make_reader` (what Foxglove's and most tools'
readers do: seek to the summary through the footer) and prints, as JSON, the message count of the iteration, the
summary's statistics, and each channel's topic. Exits 1 with the reader's error when it cannot open the file.

    python3 -m pip install mcap==1.6.0
    python3 agent/tests/support/read_mcap.py FILE.mcap
"""
import json
import sys

from mcap.reader import make_reader

with open(sys.argv[1], "rb") as f:
    try:
        reader = make_reader(f)
        summary = reader.get_summary()
        count = sum(1 for _ in reader.iter_messages())
    except Exception as e:  # the reader's own exception types vary by damage
        print(f"{type(e).__name__}: {e}", file=sys.stderr)
        sys.exit(1)
print(json.dumps({
    "messages": count,
    "summary_messages": summary.statistics.message_count if summary and summary.statistics else None,
    "topics": sorted(c.topic for c in summary.channels.values()) if summary else [],
}))
