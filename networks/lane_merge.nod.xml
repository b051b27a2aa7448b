<?xml version="1.0" encoding="UTF-8"?>
<!-- An on-ramp: the ego's ramp joins the human's single-lane main road at node M.
     Rebuild with `python networks/build.py`. -->
<nodes>
    <node id="A" x="-150.0" y="0.0" type="dead_end"/>
    <node id="Q" x="-150.0" y="-30.0" type="dead_end"/>
    <node id="M" x="0.0" y="0.0" type="zipper"/>
    <node id="B" x="150.0" y="0.0" type="dead_end"/>
</nodes>
