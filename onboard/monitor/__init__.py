"""`scarab monitor`: the shore's page over the RF bus, live or replayed from logs
(docs/rf.md, "The monitor"). onboard/monitor/command.py says why it lives here.

    shore_link  the shore on the bus: states, acks, sending commands
    picture     what the page shows at one instant (pure)
    replay      a finished run's logs as the states the boats would have sent
    shapes      the shapes it can fit, by name
    sources     live and replay behind one `view(t)`
    server      the HTTP server: the page (static/) and its JSON
"""
