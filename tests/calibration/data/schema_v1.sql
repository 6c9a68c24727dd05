-- A calibration database written by the release before migration 2 (schema of migration 1),
-- dumped with sqlite3 .dump. sqlite_store_test loads it and opens it with the current store.
PRAGMA foreign_keys=OFF;
BEGIN TRANSACTION;
CREATE TABLE schema_migrations (version INTEGER PRIMARY KEY, description TEXT NOT NULL, applied_at_unix_ms INTEGER NOT NULL);
INSERT INTO schema_migrations VALUES(1,'residuals, immutable versions, aliases',1797168762335);
CREATE TABLE residuals (
            fingerprint TEXT NOT NULL,
            statistic TEXT NOT NULL,
            session TEXT NOT NULL,
            window_index INTEGER NOT NULL,
            vehicle TEXT NOT NULL,
            plan_time_margin REAL NOT NULL,
            realized_certified_margin REAL NOT NULL,
            realized_distance REAL NOT NULL,
            plan_time REAL NOT NULL,
            site TEXT NOT NULL,
            city TEXT NOT NULL,
            received_at_unix_ms INTEGER NOT NULL,
            PRIMARY KEY (fingerprint, statistic, session, window_index)) WITHOUT ROWID;
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#0',0,'vehicle-0',1.0,0.5,0.9000000000000000222,1700000000.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#0',1,'vehicle-0',1.4782608695652172947,0.73913043478260864738,1.3782608695652174279,1700000001.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#0',2,'vehicle-0',1.9565217391304348115,0.97826086956521740578,1.8565217391304349447,1700000002.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#10',0,'vehicle-1',1.0869565217391303768,0.54347826086956518842,0.98695652173913051008,1700000300.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#10',1,'vehicle-1',1.5652173913043476716,0.78260869565217383581,1.4652173913043478048,1700000301.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#10',2,'vehicle-1',1.0434782608695651884,0.52173913043478259421,0.94347826086956521063,1700000302.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#2',0,'vehicle-2',1.2173913043478261641,0.60869565217391308209,1.1173913043478260753,1700000060.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#2',1,'vehicle-2',1.6956521739130434589,0.84782608695652172947,1.5956521739130433701,1700000061.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#2',2,'vehicle-2',1.1739130434782607537,0.58695652173913037685,1.0739130434782608869,1700000062.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#4',0,'vehicle-1',1.4347826086956521063,0.71739130434782605316,1.3347826086956522395,1700000120.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#4',1,'vehicle-1',1.9130434782608696231,0.95652173913043481157,1.8130434782608695343,1700000121.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#4',2,'vehicle-1',1.3913043478260869179,0.69565217391304345895,1.2913043478260870511,1700000122.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#6',0,'vehicle-0',1.6521739130434782705,0.82608695652173913526,1.5521739130434784037,1700000180.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#6',1,'vehicle-0',1.1304347826086955652,0.56521739130434778264,1.0304347826086956985,1700000181.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#6',2,'vehicle-0',1.608695652173913082,0.80434782608695654104,1.5086956521739129932,1700000182.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#8',0,'vehicle-2',1.8695652173913042126,0.93478260869565210633,1.7695652173913043458,1700000240.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#8',1,'vehicle-2',1.3478260869565217294,0.67391304347826086473,1.2478260869565218627,1700000241.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#8',2,'vehicle-2',1.8260869565217392462,0.91304347826086962314,1.7260869565217391574,1700000242.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#1',0,'vehicle-1',1.608695652173913082,0.80434782608695654104,1.5086956521739129932,1700000030.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#1',1,'vehicle-1',1.0869565217391303768,0.54347826086956518842,0.98695652173913051008,1700000031.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#1',2,'vehicle-1',1.5652173913043476716,0.78260869565217383581,1.4652173913043478048,1700000032.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#11',0,'vehicle-2',1.6956521739130434589,0.84782608695652172947,1.5956521739130433701,1700000330.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#11',1,'vehicle-2',1.1739130434782607537,0.58695652173913037685,1.0739130434782608869,1700000331.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#11',2,'vehicle-2',1.6521739130434782705,0.82608695652173913526,1.5521739130434784037,1700000332.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#3',0,'vehicle-0',1.8260869565217392462,0.91304347826086962314,1.7260869565217391574,1700000090.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#3',1,'vehicle-0',1.304347826086956541,0.65217391304347827052,1.2043478260869564522,1700000091.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#3',2,'vehicle-0',1.7826086956521738358,0.8913043478260869179,1.682608695652173969,1700000092.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#5',0,'vehicle-2',1.0434782608695651884,0.52173913043478259421,0.94347826086956521063,1700000150.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#5',1,'vehicle-2',1.5217391304347827052,0.76086956521739135261,1.4217391304347826164,1700000151.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#5',2,'vehicle-2',1.0,0.5,0.9000000000000000222,1700000152.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#7',0,'vehicle-1',1.2608695652173913526,0.6304347826086956763,1.1608695652173912638,1700000210.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#7',1,'vehicle-1',1.7391304347826086473,0.86956521739130432369,1.6391304347826087806,1700000211.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#7',2,'vehicle-1',1.2173913043478261641,0.60869565217391308209,1.1173913043478260753,1700000212.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#9',0,'vehicle-0',1.4782608695652172947,0.73913043478260864738,1.3782608695652174279,1700000270.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#9',1,'vehicle-0',1.9565217391304348115,0.97826086956521740578,1.8565217391304349447,1700000271.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#9',2,'vehicle-0',1.4347826086956521063,0.71739130434782605316,1.3347826086956522395,1700000272.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#0',0,'vehicle-0',1.0,0.5,0.9000000000000000222,1700000000.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#0',1,'vehicle-0',1.4782608695652172947,0.73913043478260864738,1.3782608695652174279,1700000001.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#0',2,'vehicle-0',1.9565217391304348115,0.97826086956521740578,1.8565217391304349447,1700000002.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#10',0,'vehicle-1',1.0869565217391303768,0.54347826086956518842,0.98695652173913051008,1700000300.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#10',1,'vehicle-1',1.5652173913043476716,0.78260869565217383581,1.4652173913043478048,1700000301.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#10',2,'vehicle-1',1.0434782608695651884,0.52173913043478259421,0.94347826086956521063,1700000302.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#2',0,'vehicle-2',1.2173913043478261641,0.60869565217391308209,1.1173913043478260753,1700000060.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#2',1,'vehicle-2',1.6956521739130434589,0.84782608695652172947,1.5956521739130433701,1700000061.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#2',2,'vehicle-2',1.1739130434782607537,0.58695652173913037685,1.0739130434782608869,1700000062.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#4',0,'vehicle-1',1.4347826086956521063,0.71739130434782605316,1.3347826086956522395,1700000120.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#4',1,'vehicle-1',1.9130434782608696231,0.95652173913043481157,1.8130434782608695343,1700000121.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#4',2,'vehicle-1',1.3913043478260869179,0.69565217391304345895,1.2913043478260870511,1700000122.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#6',0,'vehicle-0',1.6521739130434782705,0.82608695652173913526,1.5521739130434784037,1700000180.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#6',1,'vehicle-0',1.1304347826086955652,0.56521739130434778264,1.0304347826086956985,1700000181.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#6',2,'vehicle-0',1.608695652173913082,0.80434782608695654104,1.5086956521739129932,1700000182.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#8',0,'vehicle-2',1.8695652173913042126,0.93478260869565210633,1.7695652173913043458,1700000240.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#8',1,'vehicle-2',1.3478260869565217294,0.67391304347826086473,1.2478260869565218627,1700000241.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#8',2,'vehicle-2',1.8260869565217392462,0.91304347826086962314,1.7260869565217391574,1700000242.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#1',0,'vehicle-1',1.608695652173913082,0.80434782608695654104,1.5086956521739129932,1700000030.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#1',1,'vehicle-1',1.0869565217391303768,0.54347826086956518842,0.98695652173913051008,1700000031.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#1',2,'vehicle-1',1.5652173913043476716,0.78260869565217383581,1.4652173913043478048,1700000032.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#11',0,'vehicle-2',1.6956521739130434589,0.84782608695652172947,1.5956521739130433701,1700000330.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#11',1,'vehicle-2',1.1739130434782607537,0.58695652173913037685,1.0739130434782608869,1700000331.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#11',2,'vehicle-2',1.6521739130434782705,0.82608695652173913526,1.5521739130434784037,1700000332.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#3',0,'vehicle-0',1.8260869565217392462,0.91304347826086962314,1.7260869565217391574,1700000090.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#3',1,'vehicle-0',1.304347826086956541,0.65217391304347827052,1.2043478260869564522,1700000091.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#3',2,'vehicle-0',1.7826086956521738358,0.8913043478260869179,1.682608695652173969,1700000092.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#5',0,'vehicle-2',1.0434782608695651884,0.52173913043478259421,0.94347826086956521063,1700000150.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#5',1,'vehicle-2',1.5217391304347827052,0.76086956521739135261,1.4217391304347826164,1700000151.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#5',2,'vehicle-2',1.0,0.5,0.9000000000000000222,1700000152.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#7',0,'vehicle-1',1.2608695652173913526,0.6304347826086956763,1.1608695652173912638,1700000210.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#7',1,'vehicle-1',1.7391304347826086473,0.86956521739130432369,1.6391304347826087806,1700000211.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#7',2,'vehicle-1',1.2173913043478261641,0.60869565217391308209,1.1173913043478260753,1700000212.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#9',0,'vehicle-0',1.4782608695652172947,0.73913043478260864738,1.3782608695652174279,1700000270.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#9',1,'vehicle-0',1.9565217391304348115,0.97826086956521740578,1.8565217391304349447,1700000271.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('aaaaaaaaaaaaaaaa','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#9',2,'vehicle-0',1.4347826086956521063,0.71739130434782605316,1.3347826086956522395,1700000272.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#0',0,'vehicle-0',1.0,0.5,0.9000000000000000222,1700000000.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#0',1,'vehicle-0',1.4782608695652172947,0.73913043478260864738,1.3782608695652174279,1700000001.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#0',2,'vehicle-0',1.9565217391304348115,0.97826086956521740578,1.8565217391304349447,1700000002.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#10',0,'vehicle-1',1.0869565217391303768,0.54347826086956518842,0.98695652173913051008,1700000300.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#10',1,'vehicle-1',1.5652173913043476716,0.78260869565217383581,1.4652173913043478048,1700000301.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#10',2,'vehicle-1',1.0434782608695651884,0.52173913043478259421,0.94347826086956521063,1700000302.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#2',0,'vehicle-2',1.2173913043478261641,0.60869565217391308209,1.1173913043478260753,1700000060.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#2',1,'vehicle-2',1.6956521739130434589,0.84782608695652172947,1.5956521739130433701,1700000061.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#2',2,'vehicle-2',1.1739130434782607537,0.58695652173913037685,1.0739130434782608869,1700000062.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#4',0,'vehicle-1',1.4347826086956521063,0.71739130434782605316,1.3347826086956522395,1700000120.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#4',1,'vehicle-1',1.9130434782608696231,0.95652173913043481157,1.8130434782608695343,1700000121.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#4',2,'vehicle-1',1.3913043478260869179,0.69565217391304345895,1.2913043478260870511,1700000122.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#6',0,'vehicle-0',1.6521739130434782705,0.82608695652173913526,1.5521739130434784037,1700000180.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#6',1,'vehicle-0',1.1304347826086955652,0.56521739130434778264,1.0304347826086956985,1700000181.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#6',2,'vehicle-0',1.608695652173913082,0.80434782608695654104,1.5086956521739129932,1700000182.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#8',0,'vehicle-2',1.8695652173913042126,0.93478260869565210633,1.7695652173913043458,1700000240.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#8',1,'vehicle-2',1.3478260869565217294,0.67391304347826086473,1.2478260869565218627,1700000241.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#8',2,'vehicle-2',1.8260869565217392462,0.91304347826086962314,1.7260869565217391574,1700000242.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#1',0,'vehicle-1',1.608695652173913082,0.80434782608695654104,1.5086956521739129932,1700000030.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#1',1,'vehicle-1',1.0869565217391303768,0.54347826086956518842,0.98695652173913051008,1700000031.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#1',2,'vehicle-1',1.5652173913043476716,0.78260869565217383581,1.4652173913043478048,1700000032.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#11',0,'vehicle-2',1.6956521739130434589,0.84782608695652172947,1.5956521739130433701,1700000330.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#11',1,'vehicle-2',1.1739130434782607537,0.58695652173913037685,1.0739130434782608869,1700000331.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#11',2,'vehicle-2',1.6521739130434782705,0.82608695652173913526,1.5521739130434784037,1700000332.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#3',0,'vehicle-0',1.8260869565217392462,0.91304347826086962314,1.7260869565217391574,1700000090.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#3',1,'vehicle-0',1.304347826086956541,0.65217391304347827052,1.2043478260869564522,1700000091.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#3',2,'vehicle-0',1.7826086956521738358,0.8913043478260869179,1.682608695652173969,1700000092.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#5',0,'vehicle-2',1.0434782608695651884,0.52173913043478259421,0.94347826086956521063,1700000150.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#5',1,'vehicle-2',1.5217391304347827052,0.76086956521739135261,1.4217391304347826164,1700000151.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#5',2,'vehicle-2',1.0,0.5,0.9000000000000000222,1700000152.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#7',0,'vehicle-1',1.2608695652173913526,0.6304347826086956763,1.1608695652173912638,1700000210.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#7',1,'vehicle-1',1.7391304347826086473,0.86956521739130432369,1.6391304347826087806,1700000211.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#7',2,'vehicle-1',1.2173913043478261641,0.60869565217391308209,1.1173913043478260753,1700000212.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#9',0,'vehicle-0',1.4782608695652172947,0.73913043478260864738,1.3782608695652174279,1700000270.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#9',1,'vehicle-0',1.9565217391304348115,0.97826086956521740578,1.8565217391304349447,1700000271.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','cvar0.30','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#9',2,'vehicle-0',1.4347826086956521063,0.71739130434782605316,1.3347826086956522395,1700000272.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#0',0,'vehicle-0',1.0,0.5,0.9000000000000000222,1700000000.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#0',1,'vehicle-0',1.4782608695652172947,0.73913043478260864738,1.3782608695652174279,1700000001.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#0',2,'vehicle-0',1.9565217391304348115,0.97826086956521740578,1.8565217391304349447,1700000002.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#10',0,'vehicle-1',1.0869565217391303768,0.54347826086956518842,0.98695652173913051008,1700000300.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#10',1,'vehicle-1',1.5652173913043476716,0.78260869565217383581,1.4652173913043478048,1700000301.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#10',2,'vehicle-1',1.0434782608695651884,0.52173913043478259421,0.94347826086956521063,1700000302.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#2',0,'vehicle-2',1.2173913043478261641,0.60869565217391308209,1.1173913043478260753,1700000060.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#2',1,'vehicle-2',1.6956521739130434589,0.84782608695652172947,1.5956521739130433701,1700000061.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#2',2,'vehicle-2',1.1739130434782607537,0.58695652173913037685,1.0739130434782608869,1700000062.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#4',0,'vehicle-1',1.4347826086956521063,0.71739130434782605316,1.3347826086956522395,1700000120.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#4',1,'vehicle-1',1.9130434782608696231,0.95652173913043481157,1.8130434782608695343,1700000121.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#4',2,'vehicle-1',1.3913043478260869179,0.69565217391304345895,1.2913043478260870511,1700000122.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#6',0,'vehicle-0',1.6521739130434782705,0.82608695652173913526,1.5521739130434784037,1700000180.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#6',1,'vehicle-0',1.1304347826086955652,0.56521739130434778264,1.0304347826086956985,1700000181.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#6',2,'vehicle-0',1.608695652173913082,0.80434782608695654104,1.5086956521739129932,1700000182.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#8',0,'vehicle-2',1.8695652173913042126,0.93478260869565210633,1.7695652173913043458,1700000240.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#8',1,'vehicle-2',1.3478260869565217294,0.67391304347826086473,1.2478260869565218627,1700000241.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_DEU_Merging_MT/vehicle_tracks_01.csv.gz#8',2,'vehicle-2',1.8260869565217392462,0.91304347826086962314,1.7260869565217391574,1700000242.0,'DR_DEU_Merging_MT','Germany',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#1',0,'vehicle-1',1.608695652173913082,0.80434782608695654104,1.5086956521739129932,1700000030.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#1',1,'vehicle-1',1.0869565217391303768,0.54347826086956518842,0.98695652173913051008,1700000031.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#1',2,'vehicle-1',1.5652173913043476716,0.78260869565217383581,1.4652173913043478048,1700000032.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#11',0,'vehicle-2',1.6956521739130434589,0.84782608695652172947,1.5956521739130433701,1700000330.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#11',1,'vehicle-2',1.1739130434782607537,0.58695652173913037685,1.0739130434782608869,1700000331.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#11',2,'vehicle-2',1.6521739130434782705,0.82608695652173913526,1.5521739130434784037,1700000332.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#3',0,'vehicle-0',1.8260869565217392462,0.91304347826086962314,1.7260869565217391574,1700000090.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#3',1,'vehicle-0',1.304347826086956541,0.65217391304347827052,1.2043478260869564522,1700000091.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#3',2,'vehicle-0',1.7826086956521738358,0.8913043478260869179,1.682608695652173969,1700000092.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#5',0,'vehicle-2',1.0434782608695651884,0.52173913043478259421,0.94347826086956521063,1700000150.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#5',1,'vehicle-2',1.5217391304347827052,0.76086956521739135261,1.4217391304347826164,1700000151.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#5',2,'vehicle-2',1.0,0.5,0.9000000000000000222,1700000152.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#7',0,'vehicle-1',1.2608695652173913526,0.6304347826086956763,1.1608695652173912638,1700000210.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#7',1,'vehicle-1',1.7391304347826086473,0.86956521739130432369,1.6391304347826087806,1700000211.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#7',2,'vehicle-1',1.2173913043478261641,0.60869565217391308209,1.1173913043478260753,1700000212.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#9',0,'vehicle-0',1.4782608695652172947,0.73913043478260864738,1.3782608695652174279,1700000270.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#9',1,'vehicle-0',1.9565217391304348115,0.97826086956521740578,1.8565217391304349447,1700000271.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
INSERT INTO residuals VALUES('bbbbbbbbbbbbbbbb','nominal','DR_USA_Intersection_MA/vehicle_tracks_00.csv.gz#9',2,'vehicle-0',1.4347826086956521063,0.71739130434782605316,1.3347826086956522395,1700000272.0,'DR_USA_Intersection_MA','Berkeley',1797168762335);
CREATE TABLE versions (
            fingerprint TEXT NOT NULL,
            version INTEGER NOT NULL,
            statistic TEXT NOT NULL,
            units INTEGER NOT NULL,
            windows INTEGER NOT NULL,
            created_at_unix_ms INTEGER NOT NULL,
            note TEXT NOT NULL,
            selection TEXT NOT NULL,
            PRIMARY KEY (fingerprint, version)) WITHOUT ROWID;
INSERT INTO versions VALUES('aaaaaaaaaaaaaaaa',1,'nominal',12,36,1765600000000,'fixture','all');
CREATE TABLE version_quantiles (
            fingerprint TEXT NOT NULL,
            version INTEGER NOT NULL,
            eta REAL NOT NULL,
            k INTEGER,
            q_hat REAL NOT NULL,
            PRIMARY KEY (fingerprint, version, eta),
            FOREIGN KEY (fingerprint, version) REFERENCES versions (fingerprint, version))
            WITHOUT ROWID;
INSERT INTO version_quantiles VALUES('aaaaaaaaaaaaaaaa',1,0.050000000000000002775,NULL,1e999);
INSERT INTO version_quantiles VALUES('aaaaaaaaaaaaaaaa',1,0.10000000000000000555,12,0.75);
CREATE TABLE version_sessions (
            fingerprint TEXT NOT NULL,
            version INTEGER NOT NULL,
            sessions BLOB NOT NULL,  -- front-coded, see encode_sessions
            PRIMARY KEY (fingerprint, version),
            FOREIGN KEY (fingerprint, version) REFERENCES versions (fingerprint, version))
            WITHOUT ROWID;
INSERT INTO version_sessions VALUES('aaaaaaaaaaaaaaaa',1,X'002c44525f4445555f4d657267696e675f4d542f76656869636c655f747261636b735f30312e6373762e677a23302b0231302b01322b01342b01362b0138032e5553415f496e74657273656374696f6e5f4d412f76656869636c655f747261636b735f30302e6373762e677a2331310131300133300135300137300139');
CREATE TABLE aliases (
            fingerprint TEXT NOT NULL,
            alias TEXT NOT NULL,
            version INTEGER NOT NULL,
            updated_at_unix_ms INTEGER NOT NULL,
            PRIMARY KEY (fingerprint, alias),
            FOREIGN KEY (fingerprint, version) REFERENCES versions (fingerprint, version))
            WITHOUT ROWID;
INSERT INTO aliases VALUES('aaaaaaaaaaaaaaaa','production',1,1797168762336);
CREATE TABLE alias_history (
            fingerprint TEXT NOT NULL,
            alias TEXT NOT NULL,
            version INTEGER NOT NULL,
            previous_version INTEGER,
            changed_at_unix_ms INTEGER NOT NULL);
INSERT INTO alias_history VALUES('aaaaaaaaaaaaaaaa','production',1,NULL,1797168762336);
CREATE INDEX versions_by_statistic ON versions (fingerprint, statistic, version);
CREATE TRIGGER versions_no_update BEFORE UPDATE ON versions
            BEGIN SELECT RAISE(ABORT, 'calibration versions are immutable'); END;
CREATE TRIGGER versions_no_delete BEFORE DELETE ON versions
            BEGIN SELECT RAISE(ABORT, 'calibration versions are immutable'); END;
CREATE TRIGGER version_quantiles_no_update BEFORE UPDATE ON version_quantiles
            BEGIN SELECT RAISE(ABORT, 'calibration versions are immutable'); END;
CREATE TRIGGER version_quantiles_no_delete BEFORE DELETE ON version_quantiles
            BEGIN SELECT RAISE(ABORT, 'calibration versions are immutable'); END;
CREATE TRIGGER version_sessions_no_update BEFORE UPDATE ON version_sessions
            BEGIN SELECT RAISE(ABORT, 'calibration versions are immutable'); END;
CREATE TRIGGER version_sessions_no_delete BEFORE DELETE ON version_sessions
            BEGIN SELECT RAISE(ABORT, 'calibration versions are immutable'); END;
COMMIT;
