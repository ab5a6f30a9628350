<?xml version="1.0" encoding="UTF-8"?>
<!-- Participant #7 of the paper's pilot study (Fig. 6): the features this participant listed.
     Problem (from the state packet): score, level, pigs left, pig locations, wooden beam and plank
     locations.
     Solution (from the touch packet): the bird's launch angle and intensity (power), as every
     participant listed. -->
<taskSpec name="participant-7">
  <problem packet="state">
    <feature name="score" type="int" weight="learn">
      <extract>/state/@score</extract>
      <metric name="range" min="0" max="100000"/>
    </feature>
    <feature name="level" type="string" weight="learn">
      <extract>/state/@level</extract>
      <metric name="equality"/>
    </feature>
    <feature name="pigsLeft" type="int" weight="learn">
      <extract>/state/@pigsLeft</extract>
      <metric name="range" min="0" max="10"/>
    </feature>
    <!-- pig centres in world units; two pigs 3 units apart or more count as unrelated -->
    <feature name="pigs" type="pointset" weight="learn">
      <extract>/state/pigs/pig</extract>
      <coord>@x</coord>
      <coord>@y</coord>
      <metric name="pointset" scale="3"/>
    </feature>
    <!-- the wooden beams and planks: the rectangular wood blocks (Rect*), centres in world units -->
    <feature name="woodBeams" type="pointset" weight="learn">
      <extract>/state/blocks/block[@material='wood'][starts-with(@type, 'Rect')]</extract>
      <coord>@x</coord>
      <coord>@y</coord>
      <metric name="pointset" scale="3"/>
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
    <!-- where the shot first meets the world: the same launch in task space (weight 0, not part of the
         solution distance); it follows the pigs when the shot is reused in another state -->
    <feature name="aim" type="pointset" weight="0" follows="pigs">
      <extract>/touch/launch/aim</extract>
      <coord>@x</coord>
      <coord>@y</coord>
      <metric name="pointset" scale="3"/>
    </feature>
  </solution>
  <outcome packet="shotResult">
    <score>/shotResult/@scoreGained</score>
    <killed>/shotResult/@pigsKilled</killed>
    <success>/shotResult/@won = 'true'</success>
  </outcome>
  <retrieval strategy="adaptive" k="1" target="solution-distance"/>
  <reuse method="weighted-mean"/>
</taskSpec>
