"""The simulator (synthetic and real-imagery scenes) and truth evaluation, kept apart from processing."""
