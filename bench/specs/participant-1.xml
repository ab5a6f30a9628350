<?xml version="1.0" encoding="UTF-8"?>
<!-- Participant #1 of the paper's pilot study (Fig. 6): the features this participant listed.
     Problem (from the state packet): score, level, birds left.
     Solution (from the touch packet): the bird's launch angle and intensity (power), as every
     participant listed.
     "Whether the demonstration led to a successful completion" is not known in the state before the shot,
     so it is not a problem feature: it is the outcome's <success>, read from the shot-result packet, and
     the reuse method plays the retrieved case with the best outcome (log score, then success). -->
<taskSpec name="participant-1">
  <problem packet="state">
    <feature name="score" type="int" weight="learn">
      <extract>/state/@score</extract>
      <metric name="range" min="0" max="100000"/>
    </feature>
    <feature name="level" type="string" weight="learn">
      <extract>/state/@level</extract>
      <metric name="equality"/>
    </feature>
    <feature name="birdsLeft" type="int" weight="learn">
      <extract>/state/@birdsLeft</extract>
      <metric name="range" min="0" max="5"/>
    </feature>
  </problem>
  <solution packet="touch">
    <feature name="angle" type="float" weight="1">
      <extract>/touch/launch/@angle</extract>
      <metric name="circular" period="360"/>
    </feature>
    <feature name="power" type="float" weight="1">
      <extract>/touch/launch/@power</extract>
      <metric name="range" min="0" max="1"/>
    </feature>
  </solution>
  <outcome packet="shotResult">
    <score>/shotResult/@scoreGained</score>
    <killed>/shotResult/@pigsKilled</killed>
    <success>/shotResult/@won = 'true'</success>
  </outcome>
  <retrieval strategy="adaptive" k="1" target="solution-distance"/>
  <reuse method="best-outcome"/>
</taskSpec>
