"""The radio room: the RF policy and the optional Zenoh bus (docs/rf.md).

Nothing here is imported by a boat whose config leaves `rf.allowed` false (the
default): no Zenoh session, no socket. With it true the boat publishes its state
under `scarab/<fleet>/<boat>/...`, hears its peers and the shore's swarm commands,
and the formation still needs none of it.

    config          `rf:` (RfConfig), read like every other section
    policy          the policy as the start record and preflight state it
    keys, schema    the key space and the versioned messages (pure)
    formation_view  what the swarm looks like from the messages (pure)
    swarm_commands  what a boat does with hold, resume, change shape, return (pure)
    notices         'unit disabled' notices: the table of peers' notices (pure)
    state_message   a tick record and the health -> a state message (pure)
    bus             the Zenoh session: publish, subscribe, counters
    boat_comms      the boat process's side: poll, apply, publish at the rate
"""
