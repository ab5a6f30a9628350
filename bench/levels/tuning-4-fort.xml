<?xml version="1.0" encoding="utf-8"?>
<!-- A bench tuning level (never evaluated on): a pig behind an ice wall, pigs under a stone roof, a TNT crate beside a wooden hut. -->
<Level width="2">
  <Camera x="0" y="1" minWidth="20" maxWidth="28" />
  <Score highScore="0" />
  <Birds>
    <Bird type="BirdRed" />
    <Bird type="BirdBlack" />
    <Bird type="BirdRed" />
  </Birds>
  <Slingshot x="-8" y="-2.5" />
  <GameObjects>
    <Block type="RectFat" material="ice" x="0.0" y="-3.075" rotation="90" />
    <Block type="RectFat" material="ice" x="0.0" y="-2.22" rotation="90" />
    <Pig type="BasicSmall" material="" x="1.0" y="-3.265" rotation="0" />
    <Block type="RectSmall" material="stone" x="3.6" y="-3.075" rotation="90" />
    <Block type="RectSmall" material="stone" x="5.4" y="-3.075" rotation="90" />
    <Block type="RectBig" material="stone" x="4.5" y="-2.54" rotation="0" />
    <Pig type="BasicSmall" material="" x="4.15" y="-3.265" rotation="0" />
    <Pig type="BasicSmall" material="" x="4.85" y="-3.265" rotation="0" />
    <TNT type="" x="7.0" y="-3.17" rotation="0" />
    <Block type="RectSmall" material="wood" x="7.9" y="-3.075" rotation="90" />
    <Block type="RectSmall" material="wood" x="9.3" y="-3.075" rotation="90" />
    <Block type="RectMedium" material="wood" x="8.6" y="-2.54" rotation="0" />
    <Pig type="BasicMedium" material="" x="8.6" y="-3.1" rotation="0" />
  </GameObjects>
</Level>
